# openpi's pi05_droid checkpoint, keys as in openpi's DROID example (examples/droid/main.py):
# one exterior and one wrist image, 7 joint positions and the gripper position; the reply is a
# (15, 8) chunk of normalized joint velocities and a gripper position, 8 steps executed per chunk.
name: droid
description: >-
  pi05_droid: exterior + wrist image (224x224), joint positions (7) and gripper position (1);
  actions (15, 8): joint velocities normalized to [-1, 1] and gripper position 0 open .. 1 closed.
control_rate_hz: 15            # DROID's data-collection frequency
joint_state_max_age_ms: 200
images:
  - {key: observation/exterior_image_1_left, topic: /camera/external/color/image_raw, max_age_ms: 200,
     size: [224, 224], transform: none}
  - {key: observation/wrist_image_left, topic: /camera/wrist/color/image_raw, max_age_ms: 200,
     size: [224, 224], transform: none}
vectors:
  - key: observation/joint_position
    dtype: float64
    components:
      - {kind: joint_positions}               # 7: arm joints in arm_joints order, radians
  - key: observation/gripper_position
    dtype: float64
    components:
      - {kind: gripper, encoding: closure}    # 1: 0 open .. 1 closed
prompt_key: prompt
action:
  key: actions
  kind: joint_velocity
  horizon: 15
  dim: 8
  steps_per_chunk: 8          # open_loop_horizon of openpi's DROID example (executed at most, both modes)
  max_joint_delta_rad: 0.2    # DROID: delta = clip(v, -1, 1) * 0.2 rad per step, per joint (openpi's example)
  fields:
    - {name: v1, unit: '1', meaning: normalized joint velocity}
    - {name: v2, unit: '1', meaning: normalized joint velocity}
    - {name: v3, unit: '1', meaning: normalized joint velocity}
    - {name: v4, unit: '1', meaning: normalized joint velocity}
    - {name: v5, unit: '1', meaning: normalized joint velocity}
    - {name: v6, unit: '1', meaning: normalized joint velocity}
    - {name: v7, unit: '1', meaning: normalized joint velocity}
    - {name: gripper, unit: '1', meaning: 'gripper position, 0 open .. 1 closed'}
  gripper: {index: 7, encoding: closure, close_above: 0.55, open_below: 0.45}
