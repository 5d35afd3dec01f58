# The paper's Tac-View baseline: the per-taxel arrows as a separate image stream instead of
# composited onto the camera views. The third key carries the overlay node's Tac-View image;
# the server's input transform must put it into the third image slot (unmasked).
name: visible_touch_xarm_tacview
description: >-
  Tac-View baseline: raw agent-view and wrist images plus the Tac-View image as a third stream;
  state and action as visible_touch_xarm.
control_rate_hz: 10
joint_state_max_age_ms: 200
images:
  - {key: observation/image, topic: /camera/external/color/image_raw, max_age_ms: 200, size: [224, 224], transform: none}
  - {key: observation/wrist_image, topic: /camera/wrist/color/image_raw, max_age_ms: 200, size: [224, 224], transform: none}
  - {key: observation/tac_view_image, topic: /vt/tac_view, max_age_ms: 200, size: [224, 224], transform: none}
vectors:
  - key: observation/state
    dtype: float64
    components:
      - {kind: ee_position}
      - {kind: ee_axis_angle}
      - {kind: gripper, encoding: pm1}
      - {kind: gripper, encoding: pm1}
prompt_key: prompt
action:
  key: actions
  kind: ee_delta
  horizon: 10
  dim: 7
  steps_per_chunk: 10
  fields:
    - {name: dx, unit: m, meaning: world-frame translation}
    - {name: dy, unit: m, meaning: world-frame translation}
    - {name: dz, unit: m, meaning: world-frame translation}
    - {name: drx, unit: rad, meaning: world-frame rotation vector}
    - {name: dry, unit: rad, meaning: world-frame rotation vector}
    - {name: drz, unit: rad, meaning: world-frame rotation vector}
    - {name: grasp, unit: '1', meaning: '-1 open, +1 close'}
  gripper: {index: 6, encoding: pm1, close_above: 0.5, open_below: -0.5}
