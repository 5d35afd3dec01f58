# The paper's pi0.5 observation and action (Appendix E), in the key layout of openpi's LIBERO
# example. The third, zero-padded and masked image slot is the server's business (its input
# transform adds it), so the bridge sends two images.
name: visible_touch_xarm
description: >-
  pi0.5 fine-tuned on the xArm7 rig: agent-view and wrist images (224x224, overlay drawn in),
  8-D state [ee_pos, ee_axis_angle, grasp, grasp], 10-step chunks of world-frame EE deltas at 10 Hz.
control_rate_hz: 10
joint_state_max_age_ms: 200
images:
  - key: observation/image
    topic: /camera/external/color/image_overlay
    max_age_ms: 200
    size: [224, 224]          # height, width: openpi's resize_with_pad (letterbox, zero padding)
    transform: none           # none | rot180 | flipud, applied before resizing
  - key: observation/wrist_image
    topic: /camera/wrist/color/image_overlay/compressed   # the rig's wrist camera is compressed (overlay keeps it)
    max_age_ms: 200
    size: [224, 224]
    transform: none
vectors:
  - key: observation/state
    dtype: float64            # what openpi's examples send; the server casts to float32
    components:
      - {kind: ee_position}                   # 3: metres, robot base frame (link_base), FK of ee_frame
      - {kind: ee_axis_angle}                 # 3: rotation vector, radians, base frame
      - {kind: gripper, encoding: pm1}        # 1: -1 open .. +1 closed (measured)
      - {kind: gripper, encoding: pm1}        # duplicated: the base model's two-finger qpos convention
prompt_key: prompt
action:
  key: actions
  kind: ee_delta
  horizon: 10
  dim: 7
  steps_per_chunk: 10         # executed per chunk at most, sync and async
  fields:
    - {name: dx, unit: m, meaning: world-frame translation of the end effector this step}
    - {name: dy, unit: m, meaning: world-frame translation of the end effector this step}
    - {name: dz, unit: m, meaning: world-frame translation of the end effector this step}
    - {name: drx, unit: rad, meaning: 'world-frame rotation vector, R_next = dR * R'}
    - {name: dry, unit: rad, meaning: 'world-frame rotation vector, R_next = dR * R'}
    - {name: drz, unit: rad, meaning: 'world-frame rotation vector, R_next = dR * R'}
    - {name: grasp, unit: '1', meaning: '-1 open, +1 close (thresholded with hysteresis)'}
  gripper:
    index: 6
    encoding: pm1
    close_above: 0.5
    open_below: -0.5
