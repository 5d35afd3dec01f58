# One evaluation session at the keyboard: 30 trials of one condition on one task; the bridge
# records each trial with the operator's per-stage scores; `vt-policy eval-report` makes the table.
#   ros2 run vt_policy_bridge eval_session --ros-args --params-file config/policy/eval_session.yaml
eval_session:
  ros__parameters:
    condition: multi_arrows
    task: transfer_tube
    trials: 30
    first_trial: 0
