# The paper's Proprio baseline: the plain visible_touch_xarm inputs (raw camera images, no
# overlay) plus an aggregated 12-D contact wrench concatenated to the state (20-D).
name: visible_touch_xarm_proprio
description: >-
  Proprio baseline: raw agent-view and wrist images, 20-D state = 8-D state + 12-D contact wrench
  (per pad force and torque about the pad centre, pad frame, from the normalized taxel readings).
control_rate_hz: 10
joint_state_max_age_ms: 200
contact:
  topic: /vt/taxels           # normalized TaxelArray
  max_age_ms: 100
  layout: {rows: 3, cols: 3, pitch: 0.009}   # taxel positions in the pad frame, metres
images:
  - {key: observation/image, topic: /camera/external/color/image_raw, max_age_ms: 200, size: [224, 224], transform: none}
  - {key: observation/wrist_image, topic: /camera/wrist/color/image_raw, max_age_ms: 200, size: [224, 224], transform: none}
vectors:
  - key: observation/state
    dtype: float64
    components:
      - {kind: ee_position}
      - {kind: ee_axis_angle}
      - {kind: gripper, encoding: pm1}
      - {kind: gripper, encoding: pm1}
      - {kind: contact_wrench}                # 12: [F, T] of pad 0, then pad 1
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
