"""The exporter's overlays are ``vt-overlay replay``'s, frame for frame, on the committed sample recording.

``replay_job`` (vt_overlay's own post-hoc replay) writes each variant's overlay topics to a bag;
:class:`~vt_dataset.overlay_replay.ReplayFrames` must give the same message for every frame of
both cameras, with the recorded normalized taxels, and with the raw taxels normalized by
``--scale`` and a ``--baseline-samples`` baseline (which leaves the first frames without a fresh
taxel sample: markers only, in both).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vt_dataset.overlay_replay import ReplayFrames, robot_model, taxel_source
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import compressed_to_numpy, image_to_numpy
from vt_msgs_py.errors import ConfigError
from vt_overlay.replay import ReplayJob, replay_job
from vt_overlay.rig import load_rig

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / 'data' / 'sample'
SCALE = SAMPLE / 'scale.yaml'
RIG = ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'


def pixels(msg) -> np.ndarray:
    return compressed_to_numpy(msg) if hasattr(msg, 'format') else np.asarray(image_to_numpy(msg))


@pytest.mark.parametrize(('scale', 'baseline', 'variants'), [(None, 0, ('multi_arrows',)),
                                                              (SCALE, 5, ('avg_arrow', 'binbars'))],
                         ids=['normalized-topic', 'raw+scale+baseline'])
def test_every_frame_matches_vt_overlay_replay(tmp_path: Path, scale: Path | None, baseline: int,
                                               variants: tuple[str, ...]):
    outputs = {v: tmp_path / v for v in variants}
    stats = replay_job(ReplayJob(SAMPLE, outputs, RIG, scale, baseline))
    rig = load_rig(RIG)
    source = taxel_source(rig, list(bag_info(SAMPLE).topics), str(SAMPLE), scale, baseline)
    assert source.topic == ('/vt/taxels' if scale is None else '/vt/taxels/raw')
    ours = list(ReplayFrames(rig, robot_model(rig), source).frames(SAMPLE, variants))
    assert len(ours) == 90 and sum(f.statuses[v].markers_only for f in ours for v in variants) == stats.markers_only
    if baseline:
        assert stats.markers_only > 0          # the baseline samples are never drawn: the first frames go stale
    for variant in variants:
        for cam in rig.cameras:
            theirs = [m.decode() for m in open_bag(outputs[variant], topics=[cam.overlay_topic])]
            mine = [f for f in ours if f.topic == cam.image_topic]
            assert [f.ordinal for f in mine] == list(range(45))
            for k, (ref, frame) in enumerate(zip(theirs, mine, strict=True)):
                assert frame.statuses[variant].drawn
                np.testing.assert_array_equal(pixels(frame.message(variant)), pixels(ref),
                                              err_msg=f'{variant} {cam.name} frame {k}')


def test_only_the_wanted_frames_are_decoded_and_drawn():
    rig = load_rig(RIG)
    source = taxel_source(rig, list(bag_info(SAMPLE).topics), str(SAMPLE))
    wanted = {'/camera/external/color/image_raw': {3, 10}, '/camera/wrist/color/image_raw/compressed': {44}}
    frames = list(ReplayFrames(rig, robot_model(rig), source, tac_view=True).frames(SAMPLE, ['avg_arrow'], wanted))
    assert [(f.topic, f.ordinal) for f in frames] == [('/camera/external/color/image_raw', 3),
                                                       ('/camera/external/color/image_raw', 10),
                                                       ('/camera/wrist/color/image_raw/compressed', 44)]
    # the Tac-View image rides on the rig's first camera, as the overlay node publishes it
    assert frames[0].tac_view is not None and frames[0].tac_view.shape == (240, 480, 3)
    assert frames[2].tac_view is None


def test_raw_only_recording_without_a_scale_is_refused(tmp_path: Path):
    rig = load_rig(RIG)
    with pytest.raises(ConfigError, match='only raw taxels'):
        taxel_source(rig, ['/vt/taxels/raw', '/joint_states'], 'episode_0000')
    assert taxel_source(rig, ['/joint_states'], 'episode_0000').topic is None     # markers only, as replay
