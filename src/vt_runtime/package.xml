<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_runtime</name>
  <version>0.1.0</version>
  <description>The Visible Touch node seam: NodeContext, its rclpy adapter, a deterministic in-process executor, graph files and MCAP record/replay.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>vt_msgs</exec_depend>
  <exec_depend>vt_msgs_py</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- From pip, not rosdep (no rosdep key exists): rosbags (QoS profiles of recordings), through
       vt_msgs_py's requirements; see requirements/robot.txt. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- Tests also read recordings back with mcap and mcap-ros2-support (from pip, through vt_msgs_py's
       requirements; see requirements/robot.txt). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
