# Demonstrations on the real rig (the paper's data collection): the tactile driver and the episode
# recorder. The cameras (realsense2_camera) and the arm (xarm_ros2, report_type:=dev) run as their
# own ROS drivers; the recorder discovers their raw streams and writes one rosbag2 folder per
# episode. On the robot PC:
#   ros2 launch vt_runtime graph.launch.py graph:=$PWD/config/graph/robot_demos.yaml
#   ros2 service call /vt_dataset_recorder/toggle std_srvs/srv/Trigger     # start, then stop
#   ros2 param set /vt_dataset_recorder task "put the mug in the dishwasher" # between episodes
# Then: vt-dataset accept demos/ ...; vt-dataset export demos/episode_* --rig ... (vt_dataset README).
description: raw demonstrations (pads, cameras, arm) recorded per episode for post-hoc overlays
realtime: true
nodes:
  - package: vt_sensor_driver
    executable: driver_node
    name: driver
    parameters:
      - port: /dev/ttyUSB0
        baud: 921600
        protocol: vt1
        pads: 2
        taxels_per_pad: 9
        pad_names: [left, right]
        baseline_samples: 25
        realtime_priority: 50                    # needs an rtprio limit (vt_sensor_driver README)
  - package: vt_dataset
    executable: episode_recorder
    name: vt_dataset_recorder
    parameters:
      - output_dir: demos
        task: pick up the cube
        operator: ''
