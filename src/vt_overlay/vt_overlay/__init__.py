"""Projects per-taxel contact readings into camera images as arrows (every Visible Touch variant) with Pinocchio forward kinematics.

Public API, by module: :func:`vt_overlay.rig.load_rig` (the rig file), :class:`vt_overlay.kinematics.RobotModel`
and :class:`~vt_overlay.kinematics.FrameSet` (FK), :class:`vt_overlay.joint_tracker.JointTracker`,
:class:`vt_overlay.sync.TaxelBuffer`, :class:`vt_overlay.camera_model.CameraModel`,
:data:`vt_overlay.renderers.RENDERERS`, :class:`vt_overlay.overlay_engine.OverlayEngine` (the per-frame
pipeline), :class:`vt_overlay.overlay_node.OverlayNode`, :class:`vt_overlay.frame_stream.FrameStream`
(post-hoc frames, message by message) with :func:`vt_overlay.replay_source.taxel_source`,
:func:`vt_overlay.replay.replay_job` and
:func:`vt_overlay.replay_runner.run_replay`; the ``vt-overlay`` CLI is :mod:`vt_overlay.cli`.
"""
