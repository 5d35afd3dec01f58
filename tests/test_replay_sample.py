"""The replay graph end to end, as a user runs it: ``vt-graph run`` on the committed sample recording.

The installed console script runs ``config/graph/replay_sample.yaml`` (the overlay node and the
topic monitor) on ``data/sample`` in a subprocess from the checkout root, recording to a new
folder; the recording is then read by rosbags' ``AnyReader`` (nothing registered: the types come
from the bag's own schemas) and must hold every input message byte for byte plus, for every
camera frame, an overlay frame of the same size, encoding and stamp.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import compressed_to_numpy, image_to_numpy

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT / 'config' / 'graph' / 'replay_sample.yaml'
SAMPLE = ROOT / 'data' / 'sample'
VT_GRAPH = Path(sys.executable).parent / 'vt-graph'
OVERLAYS = {  # overlay topic -> (input topic, type)
    '/camera/external/color/image_overlay': ('/camera/external/color/image_raw', 'sensor_msgs/msg/Image'),
    '/camera/wrist/color/image_overlay/compressed': ('/camera/wrist/color/image_raw/compressed',
                                                     'sensor_msgs/msg/CompressedImage'),
}


def test_vt_graph_run_replays_the_sample_and_records_the_overlays(tmp_path: Path) -> None:
    out = tmp_path / 'replay'
    done = subprocess.run([str(VT_GRAPH), 'run', str(GRAPH.relative_to(ROOT)), '--bag', str(SAMPLE.relative_to(ROOT)),
                           '--record', str(out), '--no-progress'],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f'recorded {bag_info(out).message_count} messages to {out}' in done.stdout
    assert yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']['version'] == 9

    sample = {(m.topic, m.log_time_ns): m.data for m in open_bag(SAMPLE)}
    recorded: dict[str, list[tuple[int, object, bytes]]] = {}
    with AnyReader([out]) as reader:  # no default_typestore: every type from the bag's schemas
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, (source, msgtype) in OVERLAYS.items():
            assert types[topic] == msgtype and types[source] == msgtype
        assert types['/vt/taxels'] == 'vt_msgs/msg/TaxelArray'
        for connection, timestamp, raw in reader.messages():
            recorded.setdefault(connection.topic, []).append(
                (timestamp, reader.deserialize(raw, connection.msgtype), bytes(raw)))

    # every input message is in the recording, byte for byte, at its original log time
    copied = {(topic, t): raw for topic, items in recorded.items() for t, _, raw in items if (topic, t) in sample}
    assert copied == sample

    for topic, (source, msgtype) in OVERLAYS.items():
        frames, overlays = recorded[source], recorded[topic]
        assert len(overlays) == len(frames) == 45  # 3 s at 15 Hz: no frame dropped
        changed = 0
        for (_, frame, _), (_, overlay, _) in zip(frames, overlays, strict=True):
            assert overlay.header.stamp.sec == frame.header.stamp.sec
            assert overlay.header.stamp.nanosec == frame.header.stamp.nanosec
            assert overlay.header.frame_id == frame.header.frame_id
            if msgtype == 'sensor_msgs/msg/Image':
                assert (overlay.width, overlay.height, overlay.encoding) == (frame.width, frame.height, frame.encoding)
                before, after = image_to_numpy(frame), image_to_numpy(overlay)
            else:
                assert overlay.format == frame.format
                before, after = compressed_to_numpy(frame), compressed_to_numpy(overlay)
            assert after.shape == before.shape
            changed += int((np.abs(after.astype(np.int16) - before.astype(np.int16)) > 40).sum() > 100)
        # contact is in the sample from the start: the arrows are drawn into most frames
        assert changed >= len(frames) // 2, f'{topic}: only {changed} of {len(frames)} frames carry an overlay'

    statuses = [s for _, msg, _ in recorded['/diagnostics'] for s in msg.status]
    assert any(s.name.endswith('topic /camera/external/color/image_overlay') for s in statuses)
