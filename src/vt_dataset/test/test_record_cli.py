"""``vt-dataset record`` as a command: real graphs through vt_runtime, episodes read back with rosbags.

Two sessions, each a subprocess of the installed console script:

* the replay graph (config/graph/replay_sample.yaml: the overlay node and a topic monitor) with the
  committed sample recording played into it on the bag's clock, one scripted episode
  (``--start --duration``); every raw message of the window must come out byte for byte, nothing
  derived (overlay images, normalized taxels, /diagnostics) may;
* a wall-clock graph with vt_sensor_driver's driver node reading a fake board over a real pty,
  episodes toggled with Enter on the recorder's (pty) stdin, the session ended with SIGTERM (a
  supervisor's stop; Ctrl-C takes the same path).
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import taxels_to_numpy
from vt_msgs_py.typestore import typestore
from vt_sensor_driver.fake_device import FakeDevice

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / 'data' / 'sample'
GRAPH = ROOT / 'config' / 'graph' / 'replay_sample.yaml'
BIN = Path(sys.executable).parent / 'vt-dataset'
RAW_TOPICS = {'/camera/external/color/image_raw', '/camera/external/color/camera_info',
              '/camera/wrist/color/image_raw/compressed', '/camera/wrist/color/camera_info',
              '/joint_states', '/vt/taxels/raw'}


def read_episode(folder: Path) -> tuple[dict[str, list[tuple[int, bytes, object]]], dict[str, str]]:
    """Every message of a rosbag2 folder through rosbags' AnyReader, and the metadata's custom_data."""
    messages: dict[str, list[tuple[int, bytes, object]]] = {}
    with AnyReader([folder], default_typestore=typestore()) as reader:
        for connection, stamp, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(
                (stamp, bytes(raw), reader.deserialize(raw, connection.msgtype)))
    meta = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return messages, meta['custom_data']


def test_record_a_replayed_graph_keeps_the_raw_streams_byte_for_byte(tmp_path: Path) -> None:
    out = tmp_path / 'demos'
    done = subprocess.run([str(BIN), 'record', str(GRAPH), '--bag', str(SAMPLE), '--task', 'pick up the cube',
                           '--operator', 'alice', '-o', str(out), '--start', '--duration', '2'],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    folder = out / 'episode_0000'
    assert done.stdout.split('\t')[0] == str(folder) and sorted(p.name for p in out.iterdir()) == ['episode_0000']
    messages, custom = read_episode(folder)
    assert custom['task'] == 'pick up the cube' and custom['operator'] == 'alice'
    assert custom['graph'] == 'replay_sample.yaml'
    assert set(messages) == RAW_TOPICS       # no image_overlay, no normalized /vt/taxels, no /diagnostics
    start = bag_info(SAMPLE).start_ns
    expected: dict[str, list[tuple[int, bytes]]] = {}
    for msg in open_bag(SAMPLE, topics=sorted(RAW_TOPICS)):
        if msg.log_time_ns <= start + 2_000_000_000:
            expected.setdefault(msg.topic, []).append((msg.log_time_ns, msg.data))
    for topic, got in messages.items():
        assert [(t, data) for t, data, _ in got] == expected[topic], topic
    taxels = [m for _, _, m in messages['/vt/taxels/raw']]
    assert len(taxels) == 100 and not any(m.normalized for m in taxels)
    image = messages['/camera/external/color/image_raw'][0][2]
    assert (image.width, image.height, image.encoding) == (640, 480, 'rgb8')


def test_record_from_a_bag_with_a_corrupt_chunk_records_the_rest_and_fails(tmp_path: Path) -> None:
    """The played bag's damaged chunk is skipped (warned), the episode holds the rest, exit 1."""
    from vt_msgs_py.testing import corrupt_first_chunk

    damaged = tmp_path / 'damaged'
    corrupt_first_chunk(SAMPLE / 'sample_0.mcap', damaged / 'sample_0.mcap')
    out = tmp_path / 'demos'
    done = subprocess.run([str(BIN), 'record', str(GRAPH), '--bag', str(damaged), '--task', 'pick up the cube',
                           '-o', str(out), '--start', '--duration', '2'],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    assert '1 corrupt chunk(s) skipped' in done.stderr
    recorded = bag_info(out / 'episode_0000').message_count
    assert 0 < recorded < sum(1 for m in open_bag(SAMPLE) if m.topic in RAW_TOPICS)


def _stderr_lines(process: subprocess.Popen) -> queue.Queue:
    lines: queue.Queue = queue.Queue()

    def pump() -> None:
        for line in process.stderr:
            lines.put(line)
    threading.Thread(target=pump, daemon=True).start()
    return lines


def _wait_for(lines: queue.Queue, text: str, log: list[str], timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            continue
        log.append(line)
        if text in line:
            return line
    raise AssertionError(f'no {text!r} within {timeout} s; stderr so far:\n' + ''.join(log))


def test_record_a_live_driver_graph_with_enter_and_a_stop_signal(tmp_path: Path) -> None:
    link, out = str(tmp_path / 'tty'), tmp_path / 'demos'
    graph = tmp_path / 'driver.yaml'
    graph.write_text(yaml.safe_dump({'realtime': True, 'nodes': [{
        'package': 'vt_sensor_driver', 'executable': 'driver_node', 'name': 'driver',
        'parameters': [{'port': link, 'scale_file': str(SAMPLE / 'scale.yaml'), 'baseline_samples': 5}]}]}))
    master, slave = os.openpty()
    log: list[str] = []
    with FakeDevice('vt1', 2, 9, rate_hz=100, link=link) as device:
        device.start()
        process = subprocess.Popen([str(BIN), 'record', str(graph), '--task', 'press the pad', '--operator', 'bob',
                                    '-o', str(out)], cwd=ROOT, stdin=slave, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
        os.close(slave)
        try:
            lines = _stderr_lines(process)
            _wait_for(lines, 'Enter starts/stops an episode', log)
            for episode in ('episode_0000', 'episode_0001'):
                os.write(master, b'\n')
                assert _wait_for(lines, 'recording ', log).rstrip().endswith(f"{episode} (task 'press the pad')")
                time.sleep(1.5)
                if episode == 'episode_0000':
                    os.write(master, b'\n')
                    _wait_for(lines, f'{episode}: ', log)
            for _ in range(3):  # stopped with episode_0001 open: closed cleanly (`timeout` signals twice)
                process.send_signal(signal.SIGTERM)
                time.sleep(0.01)
            stdout, _ = process.communicate(timeout=60)
        finally:
            process.kill()
            process.wait()
            os.close(master)
    assert process.returncode == 0, ''.join(log)
    written = [line.split('\t')[0] for line in stdout.splitlines()]
    assert written == [str(out / 'episode_0000'), str(out / 'episode_0001')]
    spans = []
    for folder in written:
        messages, custom = read_episode(Path(folder))
        assert (custom['task'], custom['operator']) == ('press the pad', 'bob')
        assert set(messages) == {'/vt/taxels/raw'}     # /vt/taxels (normalized) and /diagnostics are derived
        frames = [m for _, _, m in messages['/vt/taxels/raw']]
        assert len(frames) > 30 and not any(f.normalized for f in frames)
        assert all(taxels_to_numpy(f).readings.shape == (2, 9, 3) for f in frames)
        stamps = [t for t, _, _ in messages['/vt/taxels/raw']]
        spans.append((stamps[0], stamps[-1]))
    assert spans[0][1] < spans[1][0]                   # two separate episodes
