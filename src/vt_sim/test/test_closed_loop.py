"""Closed-loop runs of config/graph/sim_demo.yaml on the wall clock, checked from their recordings.

The real loop: sim -> vt1 frames over a pty -> driver_node -> overlay_node -> bridge_node (sim
backend) <-> scripted policy server over a websocket -> /vt_sim targets -> IK -> physics; run by
vt_runtime's own ``run_graph`` (``vt-graph run`` in a subprocess, and ``python -m vt_sim.demo``).

What the overlay drew is checked against geometry computed without the overlay: the pads' poses
by MuJoCo forward kinematics of the recorded joint states, projected with the rig's pinhole. The
overlay image minus the raw image of the same stamp must show, beyond the position markers, each
pad's arrow along its +z normal (into the object) while both pads press, nothing along -z, and
nothing but markers before any contact.

Robust to a loaded machine (2 cores shared by several test suites): each run ends by itself once
the box has been held (the episode node's ``end_run``, about 10 s here) and otherwise only at a
generous bound (``--duration 60``, episode timeout 60 s), and nothing here times wall-clock
durations, so CPU load only makes a run longer. Each run has its own policy port and pty link.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import image_to_numpy, joint_state_to_dict, stamp_to_ns, taxels_to_numpy
from vt_overlay.rig import load_rig
from vt_sim.demo import free_port
from vt_sim.demo import main as demo_main
from vt_sim.model import SimRig
from vt_sim.paths import default_rig_file, workspace_root

GRAPH = 'config/graph/sim_demo.yaml'
RAW = '/camera/external/color/image_raw'
OVERLAY = '/camera/external/color/image_overlay'
#: a pixel counts as drawn when the overlay changed one of its channels by more than this
DRAWN = 40
#: position markers are discs of 3 px at 640x480; anything within this radius of a taxel is "marker"
MARKER_PX = 6
#: at rest / pressing means: so for every taxel frame this close to the image (not a transition)
WINDOW_NS = 100_000_000


def _overrides(tmp_path: Path) -> list[str]:
    """A free port and a private pty link (no collision with another run on the machine), a patient episode."""
    port, link = free_port(), tmp_path / 'pads'
    return [f'policy_server.port:={port}', f'bridge.policy_port:={port}', f'sim.tactile_link:={link}',
            f'driver.port:={link}', 'episode.episode_timeout_s:=60.0', 'episode.ready_timeout_s:=60.0']


@dataclasses.dataclass
class FrameCheck:
    stamp_ns: int
    normal: np.ndarray  # (P,) mean normalized z per pad, nearest taxel frame
    low: float  # smallest and largest pad mean z of the taxel frames within WINDOW_NS of the image
    high: float
    peak: float  # largest |mean reading| on any axis of any pad within WINDOW_NS (shear included)
    along: np.ndarray  # (P,) drawn pixels beyond the markers on the +z arrow path
    against: np.ndarray  # (P,) drawn pixels beyond the markers on the -z path
    stray: int  # drawn pixels anywhere beyond the markers' discs


def _project(k: np.ndarray, cam_m_base: np.ndarray, points: np.ndarray) -> np.ndarray:
    cam = points @ cam_m_base[:3, :3].T + cam_m_base[:3, 3]
    return np.stack([k[0, 0] * cam[:, 0] / cam[:, 2] + k[0, 2], k[1, 1] * cam[:, 1] / cam[:, 2] + k[1, 2]], axis=1)


def check_overlay(recording: Path) -> list[FrameCheck]:
    """Every external overlay frame of ``recording`` compared with its raw frame (see the module docstring)."""
    rig = load_rig(default_rig_file())
    sim = SimRig.from_rig_file(default_rig_file())
    camera = rig.camera('external')
    k, lam = camera.intrinsics.K, rig.overlay.lambda_
    taxels, joints = [], []
    for message in open_bag(recording, topics=['/vt/taxels', '/joint_states']):
        msg = message.decode()
        if message.topic == '/joint_states':
            joints.append((stamp_to_ns(msg.header.stamp), joint_state_to_dict(msg)))
        else:
            frame = taxels_to_numpy(msg)
            taxels.append((frame.stamp_ns, frame.readings.mean(axis=1)))
    taxel_stamps = np.array([s for s, _ in taxels])
    joint_stamps = np.array([s for s, _ in joints])
    raws: dict[int, np.ndarray] = {}
    checks = []
    positions = rig.sensor.positions
    for message in open_bag(recording, topics=[RAW, OVERLAY]):
        msg = message.decode()
        stamp = stamp_to_ns(msg.header.stamp)
        if message.topic == RAW:
            raws[stamp] = image_to_numpy(msg)
            continue
        raw = raws.pop(stamp, None)
        t = int(np.argmin(np.abs(taxel_stamps - stamp)))
        j = int(np.searchsorted(joint_stamps, stamp, side='left'))
        if raw is None or abs(taxel_stamps[t] - stamp) > 15_000_000 or not 0 < j < len(joints):
            continue
        drawn = (np.abs(image_to_numpy(msg).astype(int) - raw.astype(int)).max(axis=2) > DRAWN).astype(np.uint8)
        (t0, before), (t1, after) = joints[j - 1], joints[j]  # bracketing the stamp: interpolated, as the overlay
        w = (stamp - t0) / (t1 - t0)
        sim.set_joint_positions({name: before[name] + w * (after[name] - before[name]) for name in before})
        cam_m_base = np.linalg.inv(sim.body_pose(camera.parent) @ camera.parent_M_cam)
        markers = np.zeros_like(drawn)
        paths = []
        mean = taxels[t][1]
        for p, pad in enumerate(rig.sensor.pads):
            base_m_pad = sim.pad_pose(pad.name)
            to_base = lambda pts, m=base_m_pad: pts @ m[:3, :3].T + m[:3, 3]  # noqa: E731
            for u, v in _project(k, cam_m_base, to_base(positions)):
                cv2.circle(markers, (int(round(u)), int(round(v))), MARKER_PX, 1, -1)
            centre = positions.mean(axis=0)
            reach = lam * max(float(mean[p, 2]), 0.9)  # at rest: where the grasp's arrow would be
            paths.append([_project(k, cam_m_base, to_base(np.array([centre + sign * 0.3 * reach * np.eye(3)[2],
                                                                     centre + sign * 0.8 * reach * np.eye(3)[2]])))
                          for sign in (1.0, -1.0)])
        beyond = drawn * (1 - markers)

        def on_path(segment: np.ndarray, image: np.ndarray = beyond) -> int:
            mask = np.zeros_like(image)
            a, b = (tuple(int(round(c)) for c in point) for point in segment)
            cv2.line(mask, a, b, 1, 3)
            return int((image * mask).sum())

        window = np.abs(taxel_stamps - stamp) <= WINDOW_NS
        near = np.array([taxels[i][1] for i in np.flatnonzero(window)])
        z = near[:, :, 2]
        checks.append(FrameCheck(stamp, mean[:, 2].copy(), float(z.min()), float(z.max()), float(np.abs(near).max()),
                                 np.array([on_path(s[0]) for s in paths]),
                                 np.array([on_path(s[1]) for s in paths]), int(beyond.sum())))
    return checks


def assert_overlay_shows_contact(checks: list[FrameCheck]) -> None:
    # at rest: no reading on any axis (a shear reading alone draws an arrow, and must)
    rest = [c for c in checks if c.peak < 0.05]
    pressing = [c for c in checks if c.low > 0.5]
    assert len(rest) >= 3 and len(pressing) >= 3, (
        f'{len(checks)} overlay frames, {len(rest)} at rest, {len(pressing)} with both pads pressing')
    stray = [c.stray for c in rest]
    assert max(stray) <= 3, f'at rest the overlay drew beyond its markers: {stray} px'
    shown = [c for c in pressing if np.all(c.along >= 4)]
    assert len(shown) >= 3 and len(shown) >= len(pressing) // 2, (
        f'arrows along +z in only {len(shown)} of {len(pressing)} pressing frames: '
        f'{[c.along.tolist() for c in pressing[:10]]}')
    assert all(c.against.max() == 0 for c in pressing), 'drawn along -z (out of the object) while pressing'


def test_vt_graph_run_of_the_demo_graph_records_the_overlay_showing_contact(tmp_path: Path) -> None:
    """``vt-graph run config/graph/sim_demo.yaml --duration 60 --record OUT``: exit 0, contact in the overlay.

    The episode ends the run (about 10 s unloaded); 60 s only bounds it on a loaded machine.
    """
    out = tmp_path / 'run'
    command = [str(Path(sys.executable).with_name('vt-graph')), '--log-level', 'info', 'run', GRAPH,
               '--duration', '60', '--record', str(out), '--no-progress',
               *(arg for p in _overrides(tmp_path) for arg in ('--param', p))]
    done = subprocess.run(command, cwd=workspace_root(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f'exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}'
    assert 'recorded' in done.stdout and str(out) in done.stdout
    assert 'ending the run: object held' in done.stderr, done.stderr[-3000:]  # the episode ended it: lifted
    assert_overlay_shows_contact(check_overlay(out))


def test_the_demo_lifts_the_box_and_writes_its_products(tmp_path: Path, capsys, monkeypatch) -> None:
    """``python -m vt_sim.demo``: the same graph through run_graph, ended by the episode; MP4 + sheet; exit 0."""
    monkeypatch.chdir(tmp_path)  # started anywhere: it runs the graph in the checkout root, writes to --out here
    out = tmp_path / 'demo'
    params = [arg for p in _overrides(tmp_path) if p.startswith('episode.') for arg in ('--param', p)]
    status = demo_main(['--out', 'demo', '--timeout', '120', *params])
    printed = capsys.readouterr().out
    assert status == 0, printed
    assert Path.cwd() == tmp_path  # given back
    assert 'LIFTED: yes' in printed and 'ended by /episode' in printed
    assert f'vt-graph run {GRAPH} --record {out / "recording"}' in printed
    assert_overlay_shows_contact(check_overlay(out / 'recording'))
    video = imageio.get_reader(out / 'external_overlay.mp4')
    first = video.get_data(0)
    assert first.shape == (480, 640, 3) and video.count_frames() > 30
    sheet = imageio.imread(out / 'contact_sheet.png')
    assert sheet.shape == (2 * (360 + 30), 4 * 480, 3)
    assert 'contact sheet: ' in printed and 'mean normal reading per pad' in printed
