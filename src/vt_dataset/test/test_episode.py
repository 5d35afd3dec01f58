"""The first pass on scripted recordings: acceptance, lengths and contact known by construction."""

from pathlib import Path

import numpy as np
import pytest

from vt_dataset.episode import scan_episode
from vt_dataset.errors import DatasetError
from vt_dataset.export import ExportOptions, context, scan_all, scan_one
from vt_dataset.sources import StreamConfig
from vt_dataset.synthetic import ScriptedDemo, write_demo
from vt_dataset.taskstats import task_stats


def test_accepted_episode_numbers(demos: dict[str, Path], options: ExportOptions):
    scan = scan_one(options, str(demos['good_cube']))
    assert not isinstance(scan, str)
    assert (scan.task, scan.operator) == ('pick up the cube', 'alice')
    assert scan.grid_ns.size == 41                         # 0 .. 4 s at 10 Hz
    a = scan.acceptance
    assert a.accepted and a.leading_idle == 10 and a.steps == 30 and a.active_steps == 30 and a.close_events == 1
    # FK of the prismatic joints is the script's tool position exactly
    assert scan.trajectory.positions[12] == pytest.approx([0.3 + 0.02 * 0.2, 0.0, 0.2])
    # contact for t in (2.15, 3.55): ticks 2.2 .. 3.5 s
    assert np.flatnonzero(scan.contact).tolist() == list(range(22, 36))
    assert scan.summary().contact_fraction == pytest.approx(14 / 30)
    assert scan.summary().contact_onsets == 1
    # every tick has the nearest camera frame (15 Hz; a tie, as at 0.1 s, goes to the earlier frame)
    frames = scan_one(options, str(demos['good_cube']), camera_topics=True).frames
    assert frames['/camera/external/color/image_raw'][:5].tolist() == [0, 1, 3, 4, 6]


def test_rejections_with_reasons(demos: dict[str, Path], options: ExportOptions):
    results = scan_all([str(demos[k]) for k in ('still', 'no_grasp', 'short')], options, jobs=1, progress=False)
    still, no_grasp, short = results
    assert still.acceptance.reasons == ('0 non-paused step(s) after trimming 30 leading idle step(s), need 5',)
    assert no_grasp.acceptance.reasons == ('0 gripper open->close transition(s), need 1',)
    assert short.acceptance.active_steps == 3 and not short.acceptance.accepted
    rows = {r.task: r for r in task_stats([r.summary() for r in results])}
    assert rows['pick up the cube'].n == 0 and rows['pick up the cube'].rejected == 2


def test_recorded_pose_topic_replaces_fk(tmp_path: Path, rig_dir: Path):
    from vt_msgs_py.bag import BagWriter, open_bag
    from vt_msgs_py.convert import make_header
    from vt_msgs_py.typestore import new_message

    src = write_demo(tmp_path / 'src', ScriptedDemo(duration=2.0, idle_s=0.5, close_s=1.0, open_s=None), images=False)
    dst = tmp_path / 'with_pose'
    with BagWriter(dst, custom_data={'task': 'lift'}) as bag:
        for msg in open_bag(src):
            bag.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns)
        for k in range(21):
            stamp = 1_700_000_000_000_000_000 + k * 100_000_000
            pose = new_message('geometry_msgs/msg/PoseStamped', header=make_header(stamp, 'link_base'))
            pose.pose.position.x = 0.001 * k * k   # accelerating: steps of (2k+1) mm
            pose.pose.orientation.w = 1.0
            bag.write('/ee_pose', pose, stamp)
    streams = StreamConfig(ee_pose_topic='/ee_pose')
    scan = scan_episode(dst, streams, None, 10.0)
    assert scan.task == 'lift' and scan.operator == ''
    assert np.diff(scan.trajectory.positions[:, 0]) == pytest.approx(0.001 * (2 * np.arange(20) + 1))
    assert scan.acceptance.leading_idle == 0 and scan.acceptance.steps == 20


def test_missing_streams_are_clear_errors(tmp_path: Path, options: ExportOptions):
    bag = write_demo(tmp_path / 'noimg', ScriptedDemo(duration=1.0), images=False, task='')
    ctx = context(options)
    with pytest.raises(DatasetError, match='no task in the metadata'):
        scan_episode(bag, ctx.streams, ctx.kinematics.pose, 10.0)
    with pytest.raises(DatasetError, match='no frames on camera topic /camera/external'):
        scan_episode(bag, ctx.streams, ctx.kinematics.pose, 10.0, ['/camera/external/color/image_raw'],
                     options.arm_joints, task='x')
    with pytest.raises(DatasetError, match=r"joint\(s\) joint9 never on /joint_states"):
        scan_episode(bag, ctx.streams, ctx.kinematics.pose, 10.0, [], ['joint1', 'joint9'], task='x')
    assert 'no such' in scan_one(options, str(tmp_path / 'missing'))
