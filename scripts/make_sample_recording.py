#!/usr/bin/env python3
"""Generate the sample recording: a small, deterministic rosbag2 folder of a simulated grasp.

    python scripts/make_sample_recording.py -o data/sample            # what `make sample` runs
    python scripts/make_sample_recording.py -o /tmp/s --seed 3 --duration 1.5 --force

The folder is a rosbag2 bag (``metadata.yaml`` v9 + ``<folder>_0.mcap``, by
:class:`vt_msgs_py.bag.BagWriter`) plus ``scale.yaml`` and ``README.md``. A gripper descends onto
a red cube, closes (``drive_joint`` 0 -> 0.6 over 0.8-1.2 s), presses it from 1.2 s to 2.4 s
while lifting it a little, and opens at 2.4-2.8 s. Stamps are on each topic's 1/rate grid from
``--start-ns``; log time = stamp + a fixed per-stream latency. Topics:

- ``/camera/external/color/image_raw``: Image rgb8 640x480, 15 Hz (kept small by the bag's zstd
  chunks: flat gradients and a fixed noise texture repeat from frame to frame);
- ``/camera/external/color/camera_info``: the D435 colour intrinsics read from ``--camera-yaml``;
- ``/camera/wrist/color/image_raw/compressed``: CompressedImage JPEG 424x240, 15 Hz;
- ``/camera/wrist/color/camera_info``: that D435 K scaled to 424x240;
- ``/joint_states``: joint1..joint7 then drive_joint, 100 Hz, around q_ready;
- ``/vt/taxels/raw``: vt_msgs/TaxelArray, normalized=false, pads [left, right] x 9 taxels, 50 Hz,
  baseline-subtracted microtesla-like readings in each pad frame (frame ids left_pad/right_pad);
- ``/vt/taxels``: the same samples normalized: ``clip(raw / scale, -1, 1)``, 50 Hz.

``scale.yaml`` holds that per-channel scale, in microtesla per unit of normalized reading::

    pads: [left, right]
    taxels_per_pad: 9
    scale:            # [pad][taxel][axis]: pad in `pads` order, taxel index r*cols+c, axis x, y, z
      - [[sx, sy, sz], ...9 taxels]
      - [[sx, sy, sz], ...9 taxels]

so that ``normalized[p][i][a] = clip(raw[p][i][a] / scale[p][i][a], -1, 1)``; every value is > 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.convert import (
    CameraIntrinsics,
    dict_to_joint_state,
    intrinsics_to_camera_info,
    load_camera_yaml,
    numpy_to_compressed,
    numpy_to_image,
    numpy_to_taxels,
)
from vt_msgs_py.testing import shared_data_dir

# read in place from the shared data beside the checkout ($VT_SHARED_DATA or ../shared/data)
DEFAULT_CAMERA_YAML = shared_data_dir() / 'camera' / 'd435_color_640x480.yaml'
EXTERNAL = '/camera/external/color'
WRIST = '/camera/wrist/color'
JOINTS = [f'joint{i}' for i in range(1, 8)] + ['drive_joint']
Q_READY = np.array([0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0])  # rad, joint1..joint7
PADS = ('left', 'right')
GRID = 3  # 3x3 taxels per pad
PITCH = 0.009  # m between taxel centres (DESIGN.md rig layout)
# Transport latency from sample time (header stamp) to recorder (log time), ns.
LATENCY_NS = {'external': 12_000_000, 'wrist': 9_000_000, 'joints': 2_000_000, 'taxels': 3_000_000}


@dataclasses.dataclass(frozen=True)
class Config:
    """What to generate."""

    # output folder (created; must not exist unless force)
    output: Path
    # seed of every random draw (noise textures, joint phases, taxel noise, scale spread)
    seed: int
    # seconds of recording
    duration: float
    # header stamp of the first samples, int ns since the epoch
    start_ns: int
    # camera_calibration_parsers YAML of the external camera (640x480)
    camera_yaml: Path
    # JPEG quality of the wrist stream, 1..100
    jpeg_quality: int
    # replace an existing output folder that holds a previous sample
    force: bool


def smoothstep(t: float, t0: float, t1: float) -> float:
    """0 before t0, 1 after t1, a C1 cosine ramp between."""
    if t <= t0:
        return 0.0
    if t >= t1:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (t - t0) / (t1 - t0))


def gripper(t: float) -> float:
    """drive_joint, rad: closes 0 -> 0.6 over 0.8-1.2 s, opens over 2.4-2.8 s."""
    return 0.6 * (smoothstep(t, 0.8, 1.2) - smoothstep(t, 2.4, 2.8))


def press(t: float) -> float:
    """Contact envelope 0..1: rises from 1.2 s, falls back to 0 by 2.4 s."""
    return smoothstep(t, 1.2, 1.35) - smoothstep(t, 2.25, 2.4)


def approach(t: float) -> float:
    """Height of the fingertips above their grasp pose, m: down by 0.8 s, back up after 2.8 s."""
    return 0.12 * (1 - smoothstep(t, 0.0, 0.8)) + 0.12 * smoothstep(t, 2.8, 3.6)


def lift(t: float) -> float:
    """How far the held cube (and the gripper) is lifted, m: up to 4 cm while pressing."""
    return 0.04 * (smoothstep(t, 1.4, 1.9) - smoothstep(t, 1.9, 2.3))


class Trajectory:
    """Joint positions: q_ready plus small sinusoids (seeded amplitudes and phases)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.amp = rng.uniform(0.02, 0.06, 7)  # rad
        self.freq = rng.uniform(0.2, 0.5, 7)  # Hz
        self.phase = rng.uniform(0, 2 * np.pi, 7)

    def at(self, t: float) -> tuple[dict[str, float], dict[str, float]]:
        """(positions, velocities) by joint name at t seconds; rad and rad/s (scalar math: identical bits
        on every numpy)."""
        q, dq = [], []
        for j in range(7):
            w = 2 * math.pi * float(self.freq[j])
            angle = w * t + float(self.phase[j])
            q.append(float(Q_READY[j]) + float(self.amp[j]) * math.sin(angle))
            dq.append(float(self.amp[j]) * w * math.cos(angle))
        dt = 1e-4
        q.append(gripper(t))
        dq.append((gripper(t + dt) - gripper(t - dt)) / (2 * dt))
        return dict(zip(JOINTS, q, strict=True)), dict(zip(JOINTS, dq, strict=True))


class Taxels:
    """Baseline-subtracted magnetometer-like readings, (pads, 9, 3) microtesla in the pad frames."""

    # Contact centre per pad (pad-frame x, y, metres): the cube does not sit centred on either pad.
    CENTRES = {'left': (0.003, -0.002), 'right': (-0.004, 0.003)}
    SIGMA = 0.006  # m, spatial spread of the contact over the taxel grid

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        offsets = [(k - (GRID - 1) / 2) * PITCH for k in range(GRID)]
        sigma = self.SIGMA
        # math.exp, not np.exp: numpy's vectorized exp differs in the last bit between 1.26 and 2.x,
        # and the file should be byte-identical on both
        # taxel i = r*cols + c sits at x = offsets[c], y = offsets[r] in the pad frame
        self.kernel = np.array([
            [
                math.exp(-((offsets[i % GRID] - cx) ** 2 + (offsets[i // GRID] - cy) ** 2) / (2 * sigma**2))
                for i in range(GRID * GRID)
            ]
            for cx, cy in (self.CENTRES[p] for p in PADS)
        ])  # fmt: skip
        # the most pressed taxel of each pad gets the full load
        self.kernel /= self.kernel.max(axis=1, keepdims=True)
        # per-channel scale: ~100 uT (x, y) and ~400 uT (z) per unit, +-10 % per taxel and axis
        base = np.array([100.0, 100.0, 400.0])
        self.scale = np.round(base * rng.uniform(0.9, 1.1, (len(PADS), GRID * GRID, 3)), 1)

    def at(self, t: float) -> np.ndarray:
        """One sample at t seconds: noise ~N(0, 0.7) (about +-2), press ~+300 along z, shear +-80 along x."""
        env = press(t)
        shear = 80.0 * env * math.sin(2 * math.pi * (t - 1.2) / 1.2)
        readings = self.rng.normal(0.0, 0.7, (len(PADS), GRID * GRID, 3))
        readings[:, :, 0] += shear * self.kernel
        readings[:, :, 1] += 0.1 * shear * self.kernel  # a little cross-axis coupling
        readings[:, :, 2] += 300.0 * env * self.kernel
        return readings

    def normalized(self, raw: np.ndarray) -> np.ndarray:
        return np.clip(raw / self.scale, -1.0, 1.0)


class Scene:
    """Renders both cameras; static parts (and a fixed noise texture) are drawn once."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.ext_base = self._external_background()
        self.ext_noise = rng.integers(-2, 3, self.ext_base.shape, dtype=np.int16)
        self.wrist_noise = rng.integers(-2, 3, (240, 424, 3), dtype=np.int16)

    @staticmethod
    def _external_background() -> np.ndarray:
        img = np.zeros((480, 640, 3), np.float32)
        rows = np.arange(480, dtype=np.float32)[:, None]
        wall = np.array([196, 204, 214], np.float32) - 0.15 * rows  # light wall, darker down
        table = np.array([150, 112, 78], np.float32) + 0.12 * (rows - 190)  # wood, brighter towards us
        img[:190] = wall[:190, None, :]
        img[190:] = table[190:, None, :]
        img[188:192] = (90, 70, 55)  # table edge
        img = img.astype(np.uint8)
        _box(img, 60, 250, 130, 330, (40, 80, 160))  # blue box
        _box(img, 470, 230, 530, 300, (60, 150, 70))  # green block
        yy, xx = np.ogrid[:480, :640]
        img[((xx - 210) / 28.0) ** 2 + ((yy - 400) / 14.0) ** 2 <= 1] = (225, 210, 60)  # yellow puck
        return img

    def external(self, t: float) -> np.ndarray:
        img = self.ext_base.copy()
        px = 400  # pixels per metre at the cube's distance
        cube_top = 300 - int(round(lift(t) * px))
        _box(img, 300, cube_top, 350, cube_top + 50, (190, 40, 35))  # the red cube
        tips = cube_top + 30 - int(round(approach(t) * px))  # fingertips, 30 px below the cube top at grasp
        _box(img, 305, max(0, tips - 175), 345, max(1, tips - 55), (70, 72, 78))  # wrist and camera
        gap = int(round(50 + 30 * (1 - gripper(t) / 0.6)))  # inner finger gap, px: 80 open, 50 = cube width
        for x0 in (325 - gap // 2 - 12, 325 + gap // 2):
            _box(img, x0, max(0, tips - 60), x0 + 12, max(1, tips), (45, 45, 50))
        return np.clip(img.astype(np.int16) + self.ext_noise, 0, 255).astype(np.uint8)

    def wrist(self, t: float) -> np.ndarray:
        cube = 0.05 / (approach(t) + 0.05)  # camera 5 cm above the fingertips: the cube grows on approach
        table = 0.05 / (approach(t) + lift(t) + 0.05)  # the table recedes while the cube is lifted
        rows = np.arange(240, dtype=np.float32)[:, None]
        cols = np.arange(424, dtype=np.float32)[None, :]
        stripes = 6 * np.sin((cols - 212) / (14 * table) + 0.3 * np.sin(rows / 40))
        shade = 150 + 0.1 * (rows - 120) + stripes
        img = np.stack([shade, shade * 0.78, shade * 0.55], axis=-1)
        half = int(round(40 * cube))
        img[max(0, 120 - half) : 120 + half, max(0, 212 - half) : 212 + half] = (190, 40, 35)
        width = int(round(40 + 120 * gripper(t) / 0.6))  # fingertips enter from both sides as it closes
        img[70:170, :width] = (45, 45, 50)
        img[70:170, 424 - width :] = (45, 45, 50)
        return np.clip(img.astype(np.int16) + self.wrist_noise, 0, 255).astype(np.uint8)


def _box(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, colour: tuple[int, int, int]) -> None:
    """A filled box with a darker right side and bottom, for a little depth."""
    img[y0:y1, x0:x1] = colour
    dark = tuple(int(c * 0.7) for c in colour)
    img[y0:y1, max(x0, x1 - 6) : x1] = dark
    img[max(y0, y1 - 4) : y1, x0:x1] = dark


def wrist_intrinsics(external: CameraIntrinsics) -> CameraIntrinsics:
    """The wrist camera's intrinsics: the D435 640x480 K scaled to 424x240.

    A stand-in, not a calibration: scaling 4:3 to 16:9 is anisotropic (sx = 0.6625, sy = 0.5),
    whereas a real D435 424x240 mode is a binned 16:9 sensor window with its own factory K.
    """
    return dataclasses.replace(external, frame_id='wrist_color_optical_frame').scaled(424, 240)


def generate(cfg: Config) -> dict[str, int]:
    """Write the bag, scale.yaml and README.md; return message counts per topic."""
    rng = np.random.default_rng(cfg.seed)
    trajectory, taxels, scene = Trajectory(rng), Taxels(rng), Scene(rng)
    external = load_camera_yaml(cfg.camera_yaml, frame_id='external_color_optical_frame')
    wrist = wrist_intrinsics(external)
    events = []  # (log time, order, stamp, kind): written in arrival order, as a recorder would
    for kind, rate in (('external', 15), ('wrist', 15), ('joints', 100), ('taxels', 50)):
        for k in range(int(round(cfg.duration * rate))):
            stamp = cfg.start_ns + k * 10**9 // rate
            events.append((stamp + LATENCY_NS[kind], len(events), stamp, kind))
    counts: dict[str, int] = {}
    with BagWriter(
        cfg.output,
        chunk_size=8 * 2**20,
        custom_data={'generator': 'scripts/make_sample_recording.py', 'seed': str(cfg.seed)},
    ) as bag:
        for topic, msgtype in (
            (f'{EXTERNAL}/image_raw', 'sensor_msgs/msg/Image'),
            (f'{EXTERNAL}/camera_info', 'sensor_msgs/msg/CameraInfo'),
            (f'{WRIST}/image_raw/compressed', 'sensor_msgs/msg/CompressedImage'),
            (f'{WRIST}/camera_info', 'sensor_msgs/msg/CameraInfo'),
            ('/joint_states', 'sensor_msgs/msg/JointState'),
            ('/vt/taxels/raw', 'vt_msgs/msg/TaxelArray'),
            ('/vt/taxels', 'vt_msgs/msg/TaxelArray'),
        ):
            bag.add_topic(topic, msgtype)  # reliable, volatile, keep-last 5: what our nodes offer
        for log, _, stamp, kind in sorted(events):
            t = (stamp - cfg.start_ns) / 1e9
            if kind == 'external':
                image = numpy_to_image(scene.external(t), 'rgb8', stamp, external.frame_id)
                out = [
                    (f'{EXTERNAL}/image_raw', image),
                    (f'{EXTERNAL}/camera_info', intrinsics_to_camera_info(external, stamp)),
                ]
            elif kind == 'wrist':
                jpeg = numpy_to_compressed(
                    scene.wrist(t), 'jpeg', stamp, wrist.frame_id, 'rgb8', cfg.jpeg_quality
                )
                out = [
                    (f'{WRIST}/image_raw/compressed', jpeg),
                    (f'{WRIST}/camera_info', intrinsics_to_camera_info(wrist, stamp)),
                ]
            elif kind == 'joints':
                positions, velocities = trajectory.at(t)
                out = [('/joint_states', dict_to_joint_state(positions, stamp, velocities))]
            else:
                raw = taxels.at(t)
                frames = [f'{p}_pad' for p in PADS]
                normalized = taxels.normalized(raw)
                out = [
                    ('/vt/taxels/raw', numpy_to_taxels(raw, PADS, False, stamp, frames)),
                    ('/vt/taxels', numpy_to_taxels(normalized, PADS, True, stamp, frames)),
                ]
            for topic, msg in out:
                bag.write(topic, msg, log, publish_time_ns=stamp + LATENCY_NS[kind] // 2)
                counts[topic] = counts.get(topic, 0) + 1
    scale = {'pads': list(PADS), 'taxels_per_pad': GRID * GRID, 'scale': taxels.scale.tolist()}
    (cfg.output / 'scale.yaml').write_text(
        '# Per-channel scale of /vt/taxels/raw, microtesla per unit: normalized = clip(raw / scale, -1, 1).\n'
        '# scale[pad][taxel][axis]: pads in `pads` order, taxel index r*cols+c, x, y, z in the axes the driver publishes (the chip axes, which the rig file `axes` entry maps to the pad frame).\n'
        + yaml.safe_dump(scale, default_flow_style=None, sort_keys=False, width=120)
    )
    write_readme(cfg, counts)
    return counts


def write_readme(cfg: Config, counts: dict[str, int]) -> None:
    files = sorted(p for p in cfg.output.iterdir() if p.name != 'README.md')
    sizes = '\n'.join(f'| `{p.name}` | {p.stat().st_size:,} |' for p in files)
    topics = '\n'.join(f'| `{t}` | {n} |' for t, n in sorted(counts.items()))
    (cfg.output / 'README.md').write_text(f"""# Sample recording (generated)

A synthetic {cfg.duration:g} s grasp: the gripper descends onto a red cube, closes (`drive_joint`
0 -> 0.6 rad over 0.8-1.2 s), presses and lifts it (contact from 1.2 s to 2.4 s: about +300 uT along
each pad's normal, a +-80 uT shear along x) and opens again over 2.4-2.8 s. Nothing here was recorded
on a robot. This folder is a rosbag2 bag (`metadata.yaml` version 9 + `{cfg.output.name}_0.mcap`, zstd
chunks); `ros2 bag info {cfg.output}`, Foxglove, rosbags and
`vt_msgs_py.bag.open_bag('{cfg.output}')` read it.

Regenerate with `make sample`, or (the same bytes for the same seed, on numpy 1.26 and 2.x with the
pinned OpenCV; `test_bag_sample_recording.py` checks that this folder is up to date):

    python scripts/make_sample_recording.py -o {cfg.output} --seed {cfg.seed} \\
        --duration {cfg.duration:g} --force

The external camera_info carries the factory intrinsics of an Intel RealSense D435 colour stream at
640x480, read at generation time from `{cfg.camera_yaml.name}` (shared data; its README gives the
source, dash-robotics/perception, and a licence note: the numbers are measured values only). The wrist
camera_info is that K scaled to 424x240: a stand-in, not a calibration. `scale.yaml` is the
per-channel scale between `/vt/taxels/raw` and `/vt/taxels`: `normalized = clip(raw / scale, -1, 1)`,
indexed `scale[pad][taxel][axis]` (pads in its `pads` order, taxel index r*cols+c, x, y, z in the axes the driver publishes: the chip's).
Log times are the header stamps plus a fixed latency per stream (cameras 12 / 9 ms, joints 2 ms,
taxels 3 ms).

| topic | messages |
|---|---|
{topics}

| file | bytes |
|---|---|
{sizes}
""")


def parse_args(argv: list[str] | None = None) -> Config:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add = parser.add_argument
    add(
        '-o', '--output', type=Path, required=True, help='new output folder (a rosbag2 bag), e.g. data/sample'
    )
    add('--seed', type=int, default=0, help='seed of all random draws (default 0)')
    add('--duration', type=float, default=3.0, help='seconds of recording, (0, 60] (default 3.0)')
    add('--start-ns', type=int, default=1_735_689_600_000_000_000, help='first stamp, int ns (%(default)s)')
    add('--camera-yaml', type=Path, default=DEFAULT_CAMERA_YAML, help='640x480 calibration (%(default)s)')
    add('--jpeg-quality', type=int, default=75, help='JPEG quality of the wrist stream, 1..100 (default 75)')
    add('--force', action='store_true', help='replace the output folder if it holds a previous sample')
    a = parser.parse_args(argv)
    if not 0 < a.duration <= 60:
        parser.error(f'--duration must be in (0, 60] seconds, got {a.duration}')
    if not 1 <= a.jpeg_quality <= 100:
        parser.error(f'--jpeg-quality must be in 1..100, got {a.jpeg_quality}')
    return Config(a.output, a.seed, a.duration, a.start_ns, a.camera_yaml, a.jpeg_quality, a.force)


def main(argv: list[str] | None = None) -> int:
    cfg = parse_args(argv)
    if cfg.output.exists() and any(cfg.output.iterdir()):
        if not (cfg.force and (cfg.output / 'metadata.yaml').is_file()):
            sys.exit(f'{cfg.output}: exists; --force replaces a previous sample (with metadata.yaml)')
        shutil.rmtree(cfg.output)
    counts = generate(cfg)
    total = sum(p.stat().st_size for p in cfg.output.iterdir())
    sys.stdout.write(f'{cfg.output}: {sum(counts.values())} messages, {total / 1e6:.2f} MB\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
