# Bridge on the real xArm7 through UFACTORY's Python SDK (pip install xarm-python-sdk). Servo mode:
# targets are interpolated and streamed at 200 Hz; nothing else may command the arm meanwhile,
# and nothing else publishes /joint_states (the bridge does, from the SDK's reads).
# The controller's TCP offset must put the TCP at link_tcp (xArm gripper: z = 172 mm).
#   ros2 run vt_policy_bridge bridge_node --ros-args --params-file config/policy/bridge_xarm_sdk.yaml
bridge_node:
  ros__parameters:
    schema: visible_touch_xarm
    backend: xarm_sdk
    xarm_ip: 192.168.1.185
    xarm_mode: 1
    servo_rate_hz: 200.0
    urdf_path: config/urdf/xarm7_vt.urdf
    ee_frame: link_tcp
    policy_host: 192.168.1.50          # the GPU machine running the openpi policy server
    policy_port: 8000
    execution_mode: async
    # replies over half a chunk (500 ms) only stop costing waits with servers that compute in
    # parallel, e.g. one per GPU: policy_connections: 2, policy_endpoints: ['192.168.1.51:8000']
    # (never several connections to one openpi server: it computes one request at a time)
    record_dir: /data/vt_episodes
    zero_service: /vt/zero
    # the table-top box the TCP may reach, link_base frame, metres
    workspace_min: [0.20, -0.40, 0.02]
    workspace_max: [0.70, 0.40, 0.55]
    max_step_translation_m: 0.03
    max_step_rotation_rad: 0.15
