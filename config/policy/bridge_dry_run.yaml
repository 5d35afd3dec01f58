# Bridge on the dry-run arm: logs every command and simulates the arm, so the whole loop (policy
# server, chunks, safety, recording) runs without hardware.
#   vt-policy serve-scripted --port 8000 &
#   ros2 run vt_policy_bridge bridge_node --ros-args --params-file config/policy/bridge_dry_run.yaml
bridge_node:
  ros__parameters:
    schema: visible_touch_xarm
    backend: dry_run
    urdf_path: config/urdf/xarm7_vt.urdf
    policy_host: 127.0.0.1
    policy_port: 8000
    execution_mode: async
    record_dir: out/episodes
    zero_service: /vt/zero
