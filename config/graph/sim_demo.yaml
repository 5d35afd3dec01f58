# The embedded default of `make demo`: the simulated rig in a closed loop, in real time.
#   sim (MuJoCo) --vt1 frames over a pty--> driver --/vt/taxels--> overlay --image_overlay--> bridge
#   bridge --ws (openpi)--> scripted policy server; bridge --/vt_sim/*_target--> sim
# Run it:   vt-graph run config/graph/sim_demo.yaml --record out/sim_1     (ends when the episode does)
# The demo: .venv/bin/python -m vt_sim.demo  (= make demo: this run through vt_runtime's run_graph and
#           Recorder, with a free port and a private pty link, then the MP4 and the contact sheet)
# Paths are relative to the checkout root (the working directory of `make demo`).
description: simulated xArm7 rig, one scripted grasp-and-lift through the real driver, overlay and bridge
realtime: true
nodes:
  - package: vt_sim
    executable: sim_node
    name: sim
    parameters:
      - rig: config/rig/sim_xarm7.yaml
        tactile_mode: pty
        tactile_link: /tmp/vt_sim_pads
        start_tool_xyz: [0.42, 0.0, 0.128]   # 12 cm above the grasp: the scripted policy descends 12 cm
        object_xy: [0.42, 0.0]
  - package: vt_sensor_driver
    executable: driver_node
    name: driver
    parameters:
      - port: /tmp/vt_sim_pads
        pads: 2
        taxels_per_pad: 9
        pad_names: [left, right]
        counts_to_microtesla: 1.0          # vt_sim's chip: 1 count per microtesla
        baseline_samples: 25
        scale_file: src/vt_sim/vt_sim/data/sim_scale.yaml
  - package: vt_overlay
    executable: overlay_node
    name: overlay
    parameters:
      - rig: config/rig/sim_xarm7.yaml
  - package: vt_sim
    executable: scripted_policy
    name: policy_server
    parameters:
      - port: 18765
  - package: vt_policy_bridge
    executable: bridge_node
    name: bridge
    parameters:
      - backend: sim
        urdf_path: config/urdf/xarm7_vt.urdf
        ee_frame: link_tcp
        policy_port: 18765
        execution_mode: sync
        record_dir: ''                     # vt-graph run --record records every topic
        zero_service: /vt/zero
        # the sim rig's wrist camera is a raw Image (the schema's default is the paper rig's compressed one)
        image_topics: [observation/wrist_image=/camera/wrist/color/image_overlay]
  - package: vt_sim
    executable: demo_episode
    name: episode
    parameters:
      - task: lift
        episode_timeout_s: 25.0
        end_run: true                      # the episode over: vt-graph run / vt_sim.demo stop here
