# The real rig: ESP32 pads on the serial port, the overlay on both RealSense streams, and the
# policy bridge driving an xArm7 through the Python SDK. On the robot PC:
#   ros2 launch vt_runtime graph.launch.py graph:=$PWD/config/graph/robot.yaml
# Edit the port, the scale file, the policy server and the arm's IP for your lab; everything
# else comes from the rig file. The arm and the cameras are started by their own drivers
# (realsense2_camera; with backend xarm_sdk the bridge itself publishes /joint_states).
# Relative paths are relative to the working directory the launch is started from.
description: xArm7 + two 3x3 magnetic pads + two D435, pi0.5 over the openpi protocol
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
        scale_file: config/sensor/scale.yaml     # from: vt-sensor stats DEMOS... -o config/sensor/scale.yaml
  - package: vt_overlay
    executable: overlay_node
    name: overlay
    parameters:
      - rig: config/rig/xarm7_d435.yaml
  - package: vt_policy_bridge
    executable: bridge_node
    name: bridge
    parameters:
      - backend: xarm_sdk
        xarm_ip: 192.168.1.185
        policy_host: 127.0.0.1
        policy_port: 8000
        urdf_path: config/urdf/xarm7_vt.urdf
        schema: visible_touch_xarm
        image_topics: [observation/image=/camera/external/color/image_overlay,
                       observation/wrist_image=/camera/wrist/color/image_overlay/compressed]
        zero_service: /vt/zero
