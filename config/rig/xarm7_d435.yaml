# The paper's rig: UFACTORY xArm7 + xArm gripper, two 3x3 magnetic pads on the inner finger faces,
# an external Intel RealSense D435 in front of the robot and a wrist camera on the flange.
# Format: DESIGN.md "Rig file" (paths relative to this file, lengths in metres, angles in radians,
# rpy = URDF fixed-axis roll-pitch-yaw, colours RGB). Check a change with:
#   vt-overlay check-rig data/sample --rig config/rig/xarm7_d435.yaml -o /tmp/rig.png
robot:
  urdf: ../urdf/xarm7_vt.urdf
  base_frame: link_base
  joint_state_topic: /joint_states      # xarm_ros2: remap from /xarm/joint_states
  joint_names: {}                       # JointState name -> URDF joint name (xarm_ros2 uses the URDF names)

sensor:
  taxel_topic: /vt/taxels               # normalized; replaying raw-only recordings: --scale FILE
  layout: {rows: 3, cols: 3, pitch: 0.009}
  # Pad frames (DESIGN.md): origin at the pad centre, z towards the other finger (the grasped
  # object), x towards the fingertip. Both finger frames have z along the finger towards the tip
  # (parallel to link_eef z for every drive_joint), and their meshes' bounding boxes
  # (shared/data/xarm7/joints.json, finger_mesh_bbox_in_finger_frame) put the inner faces at
  # y = -0.0260032 (left finger) and y = +0.0260032 (right finger), z in [-0.0059, 0.0610].
  # The pad centre sits on that face, 16 mm short of the tip (z = 0.045), centred across the finger.
  #   left:  x_pad = +z_finger, y_pad = -x_finger, z_pad = -y_finger  -> rpy (pi/2, -pi/2, 0)
  #   right: x_pad = +z_finger, y_pad = +x_finger, z_pad = +y_finger  -> rpy (-pi/2, -pi/2, 0)
  pads:
    - name: left
      link: left_finger
      xyz: [0.0, -0.0260032, 0.045]
      rpy: [1.5707963267948966, -1.5707963267948966, 0.0]
      color: [0, 200, 255]              # cyan/blue (paper, Appendix A)
      axes: [x, y, z]                   # chip axes -> pad axes; e.g. [x, -y, -z] for a mirrored board
    - name: right
      link: right_finger
      xyz: [0.0, 0.0260032, 0.045]
      rpy: [-1.5707963267948966, -1.5707963267948966, 0.0]
      color: [255, 0, 160]              # magenta/red
      axes: [x, y, z]

cameras:
  - name: external
    image_topic: /camera/external/color/image_raw
    info_topic: /camera/external/color/camera_info
    # Fallback until CameraInfo arrives: D435 colour stream, 640x480, factory intrinsics as published
    # by realsense2_camera (shared/data/camera/d435_color_640x480.yaml; source: dash-robotics/perception
    # README, commit 1d7c32f8). Replace with your own unit's calibration.
    intrinsics:
      width: 640
      height: 480
      K: [616.8246459960938, 0.0, 321.81976318359375, 0.0, 616.609375, 239.91116333007812, 0.0, 0.0, 1.0]
      D: [0.0, 0.0, 0.0, 0.0, 0.0]
      distortion_model: plumb_bob
    parent: link_base                   # static: calibrated once
    # 0.62 m from the pads, in front of the robot (+x) and 35 degrees to its left (+y), 22 degrees
    # above them, looking at the fingertips at q_ready = [0, -0.3, 0, 0.6, 0, 0.9, 0] (link_tcp at
    # (0.356, 0, 0.141) in link_base) from off the fingers' closing plane, so that both pad grids are
    # seen in perspective rather than edge-on (neighbouring taxels about 6 px apart at 640x480); aimed
    # 7 cm above the pads so that they land on the fingertips of data/sample's drawn gripper
    # (image rows 290-310). Image down = -z of the base. Optical frame: z forward, x right, y down.
    xyz: [0.826, 0.3285, 0.3901]
    rpy: [-1.8521175782, 0.0, 2.1807963268]
  - name: wrist
    image_topic: /camera/wrist/color/image_raw/compressed
    info_topic: /camera/wrist/color/camera_info
    parent: link_eef                    # moves with the arm: FK every frame
    # On the flange, 75 mm off the gripper axis (+x of link_eef), 15 mm up, looking along the
    # gripper at a point 130 mm out on its axis (the pads sit at 100-160 mm); image x = link_eef +y.
    xyz: [0.075, 0.0, 0.015]
    rpy: [-0.5779019369622456, 0.0, 1.5707963267948966]

# lambda: `vt-overlay tune-lambda data/sample --rig config/rig/xarm7_d435.yaml --pixels 40` proposes
# 0.040 from the external camera (pads at 0.62 m; 0.015 from the wrist camera, whose pads are at 0.16 m).
# One scalar per sensor source (paper, Section 3.1): the external camera's value, so that typical contact
# draws a 40 px arrow there; the wrist camera then draws it about 2.5 times longer.
overlay:
  variant: avg_arrow
  sigma: 1.0
  lambda: 0.04          # metres of arrow per unit normalized reading; see the note below
  alpha: 0.8
  threshold: 0.05
  binbars: {x: 0.05, y: 0.95, width: 0.03, height: 0.3}
  tac_view: false
