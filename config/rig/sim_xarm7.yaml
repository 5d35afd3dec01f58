# The simulated rig (vt_sim): the same rig-file contract as a real rig (DESIGN.md), and the only
# description of pads and cameras the simulator uses. vt_sim builds its MuJoCo model from this file
# and the URDF it names, so the overlay's Pinocchio model and the simulated bodies share every frame.
#
# Pads: on the inner faces of the xArm finger tips (finger mesh bbox: inner face at y = -/+0.0260032 m in
# the finger frame); origin = centre of the pad's contact surface, z = outward normal (towards the
# object), x = towards the fingertip (finger +z). Readings are published in pad axes (axes: identity).
# Cameras: ideal pinholes (D = 0). external = a D435's factory 640x480 K, 0.37 m from a point 13 cm above
# the object, in front of the robot, to its left and above, so the pads' normals (the closing axis) run
# across the image and the gripper (about 180 px wide) stays in view from the start pose through the
# 12 cm lift; wrist = 224x224 on link_eef, looking past the fingertips.
robot:
  urdf: ../urdf/xarm7_vt.urdf
  base_frame: link_base
  joint_state_topic: /joint_states
sensor:
  taxel_topic: /vt/taxels
  # the sim driver's per-channel scale (vt-sim make-scale): replay and export normalize a raw-only
  # recording (vt-dataset record keeps /vt/taxels/raw) with it
  scale_file: ../../src/vt_sim/vt_sim/data/sim_scale.yaml
  layout: {rows: 3, cols: 3, pitch: 0.009}
  pads:
    - {name: left, link: left_finger, xyz: [0.0, -0.0260032, 0.045], rpy: [1.5707963267948966, -1.5707963267948966, 0.0],
       color: [0, 200, 255]}
    - {name: right, link: right_finger, xyz: [0.0, 0.0260032, 0.045], rpy: [-1.5707963267948966, -1.5707963267948966, 0.0],
       color: [255, 0, 160]}
cameras:
  - name: external
    image_topic: /camera/external/color/image_raw
    info_topic: /camera/external/color/camera_info
    intrinsics:
      width: 640
      height: 480
      K: [616.8246459960938, 0.0, 321.81976318359375, 0.0, 616.609375, 239.91116333007812, 0.0, 0.0, 1.0]
      D: [0.0, 0.0, 0.0, 0.0, 0.0]
      distortion_model: plumb_bob
    parent: link_base
    xyz: [0.70, 0.18, 0.295]
    rpy: [-2.030993574157792, 0.0, 2.1421338066285234]
  - name: wrist
    image_topic: /camera/wrist/color/image_raw
    info_topic: /camera/wrist/color/camera_info
    intrinsics:
      width: 224
      height: 224
      K: [150.0, 0.0, 111.5, 0.0, 150.0, 111.5, 0.0, 0.0, 1.0]
      D: [0.0, 0.0, 0.0, 0.0, 0.0]
      distortion_model: plumb_bob
    parent: link_eef
    xyz: [0.075, 0.0, 0.035]
    rpy: [-0.4506613260806336, 0.0, 1.5707963267948966]
overlay:
  variant: avg_arrow
  sigma: 1.0
  lambda: 0.016        # metres of arrow per unit reading: the grasp reads ~0.93 along +z, so each pad's
                       # arrow reaches 15 mm into the 40 mm box, about 20 px on screen, heads 10 mm apart
  binbars: {x: 0.62, y: 0.62, width: 0.02, height: 0.2}   # right of the gripper, inside the contact sheet's crop
  alpha: 0.8
  threshold: 0.05
