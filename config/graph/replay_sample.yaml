# The replay demo (`python -m vt_runtime.demo`, what `make demo` runs until the simulated rig exists):
# the overlay node draws contact into both cameras of the generated sample recording, and the topic
# monitor reports on /diagnostics what the graph hears. Run it by hand:
#   vt-graph run config/graph/replay_sample.yaml --bag data/sample --record out/replay
# The same file on a ROS machine: ros2 launch vt_runtime graph.launch.py graph:=$PWD/config/graph/replay_sample.yaml
# Paths in parameters are relative to the checkout root (the working directory of `make demo`).
description: the sample recording through the overlay, on the bag's clock as fast as possible
realtime: false
nodes:
  - package: vt_overlay
    executable: overlay_node
    name: overlay
    parameters:
      - rig: config/rig/xarm7_d435.yaml
  - package: vt_runtime
    executable: topic_monitor
    name: topic_monitor
    parameters:
      - topics: [/camera/external/color/image_raw, /camera/external/color/image_overlay,
                 /camera/wrist/color/image_raw/compressed, /camera/wrist/color/image_overlay/compressed,
                 /joint_states, /vt/taxels]
        types: [sensor_msgs/msg/Image, sensor_msgs/msg/Image,
                sensor_msgs/msg/CompressedImage, sensor_msgs/msg/CompressedImage,
                sensor_msgs/msg/JointState, vt_msgs/msg/TaxelArray]
        period_s: 1.0
        stale_after_s: 0.5
