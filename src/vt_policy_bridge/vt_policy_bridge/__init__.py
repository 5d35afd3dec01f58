"""Bridges overlaid images and robot state to a pi0.5 policy server (openpi websocket protocol) and
executes its action chunks safely on an xArm7.

Modules, one concern each: :mod:`~vt_policy_bridge.openpi` (protocol, bounded client, scripted
server), :mod:`~vt_policy_bridge.schemas` (observation schemas as YAML),
:mod:`~vt_policy_bridge.observation` (latest messages -> observation, stale inputs refused),
:mod:`~vt_policy_bridge.actions` and :mod:`~vt_policy_bridge.chunking` (steps and chunk timing),
:mod:`~vt_policy_bridge.safety`, :mod:`~vt_policy_bridge.backends` (dry-run, xArm SDK,
xarm_ros2, plug-ins such as vt_sim's), :mod:`~vt_policy_bridge.episode` (one episode, tick by
tick), :mod:`~vt_policy_bridge.bridge_node` (the ROS node), :mod:`~vt_policy_bridge.evaluation`
(keyboard sessions, the paper's table) and :mod:`~vt_policy_bridge.cli` (``vt-policy``).
"""
