"""Launch any Visible Touch graph file as ROS 2 nodes: ``ros2 launch vt_runtime graph.launch.py graph:=FILE``.

The graph file is the one ``vt-graph run`` executes in-process; the translation into
``launch_ros`` Node arguments (package, executable, name, namespace, parameters as dicts and
params files, remappings) lives in :func:`vt_runtime.graph.launch_node_arguments`, so the
robot graph and the replayed graph cannot drift apart. The file's ``realtime`` flags do not
apply here: under ROS every node runs on ROS time.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from vt_runtime.graph import launch_node_arguments, load_graph


def _nodes(context, *args, **kwargs):
    graph = load_graph(LaunchConfiguration('graph').perform(context), check_nodes=False)
    return [Node(**arguments) for arguments in launch_node_arguments(graph)]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument(
            'graph',
            description='Path of the graph file (YAML: nodes with package, executable, name, namespace, '
                        'parameters, remappings), e.g. $(find-pkg-share vt_runtime)/... or config/graph/x.yaml',
        ),
        OpaqueFunction(function=_nodes),
    ])
