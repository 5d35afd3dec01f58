"""Test helpers for vt_overlay: the repo's rig and URDF, the sample recording, a small known-geometry rig.

The small rig ("bench"): a base, one revolute joint ``lift`` about z carrying ``finger`` 0.5 m
in front (+x) of the base, and a second pad link ``thumb`` fixed on the base at (0.6, 0.1, 0).
Two pads, 3x3 grid, pitch 0.01 m, each facing the camera: pad z = -x of its link, pad x = z of
its link, pad y = y of its link (rpy (0, -pi/2, 0)). The camera sits at the base origin looking along +x (optical z = base x,
optical x = -base y, optical y = -base z), so a point (X, Y, Z) in the base projects to
u = fx * (-Y) / X + cx, v = fy * (-Z) / X + cy: every expected pixel is written by hand.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from vt_msgs_py.convert import TaxelFrame
from vt_msgs_py.testing import shared_data
from vt_overlay.geometry import rpy_matrix
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import load_rig

REPO = Path(__file__).resolve().parents[3]
RIG = REPO / 'config' / 'rig' / 'xarm7_d435.yaml'
URDF = REPO / 'config' / 'urdf' / 'xarm7_vt.urdf'
SAMPLE = REPO / 'data' / 'sample'
#: third-party data is read in place through vt_msgs_py.testing (fails loudly when absent, never skips)
XARM_URDF = shared_data('xarm7/xarm7_gripper.urdf')
JOINTS_JSON = shared_data('xarm7/joints.json')

BENCH_URDF = textwrap.dedent('''\
    <?xml version="1.0"?>
    <robot name="bench">
      <link name="base"/>
      <link name="finger"/>
      <link name="thumb"/>
      <joint name="lift" type="revolute">
        <parent link="base"/><child link="finger"/>
        <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="1" velocity="1"/>
      </joint>
      <joint name="thumb_fix" type="fixed">
        <parent link="base"/><child link="thumb"/>
        <origin xyz="0.6 0.1 0" rpy="0 0 0"/>
      </joint>
    </robot>
    ''')

#: pad frame in its link: x -> link z, y -> link y, z -> link -x
PAD_ROTATION = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
#: optical frame in the base: z = base x, x = -base y, y = -base z  (rpy of that rotation)
CAMERA_RPY = [-np.pi / 2, 0.0, -np.pi / 2]
FX, FY, CX, CY = 500.0, 520.0, 320.0, 240.0


def bench_rig_text(**overrides: str) -> str:
    """Rig YAML for the bench; ``overrides`` replace whole top-level blocks."""
    blocks = {
        'robot': 'robot:\n  urdf: bench.urdf\n  base_frame: base\n',
        'sensor': textwrap.dedent('''\
            sensor:
              taxel_topic: /vt/taxels
              layout: {rows: 3, cols: 3, pitch: 0.01}
              pads:
                - {name: left, link: finger, xyz: [0, 0, 0], rpy: [0, -1.5707963267948966, 0], color: [0, 200, 255]}
                - {name: right, link: thumb, xyz: [0, 0, 0], rpy: [0, -1.5707963267948966, 0], color: [255, 0, 160]}
            '''),
        'cameras': textwrap.dedent(f'''\
            cameras:
              - name: front
                image_topic: /cam/front/image_raw
                info_topic: /cam/front/camera_info
                intrinsics: {{width: 640, height: 480, K: [{FX}, 0, {CX}, 0, {FY}, {CY}, 0, 0, 1], D: []}}
                parent: base
                xyz: [0, 0, 0]
                rpy: {list(CAMERA_RPY)}
              - name: side
                image_topic: /cam/side/image_raw/compressed
                intrinsics: {{width: 320, height: 240, K: [250, 0, 160, 0, 250, 120, 0, 0, 1], D: []}}
                parent: base
                xyz: [0, 0, 0]
                rpy: {list(CAMERA_RPY)}
            '''),
        'overlay': 'overlay:\n  variant: multi_arrows\n  lambda: 0.02\n  alpha: 1.0\n',
    }
    blocks.update(overrides)
    return ''.join(blocks.values())


def project(point: np.ndarray) -> np.ndarray:
    """Expected pixel of a base-frame point for the bench camera (hand-written pinhole)."""
    x, y, z = point
    return np.array([FX * (-y) / x + CX, FY * (-z) / x + CY])


PITCH = 0.01
GRID = np.array([[(c - 1) * PITCH, (r - 1) * PITCH, 0.0] for r in range(3) for c in range(3)])


def engine_for(path, lift: float = 0.0, reading: np.ndarray | None = None) -> OverlayEngine:
    rig = load_rig(path)
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))
    engine.joints.update(['lift'], [lift], 0)
    if reading is not None:
        engine.add_taxels(TaxelFrame(0, ('left', 'right'), reading, True, ('l', 'r')))
    return engine


def expected_points(lift: float, reading: np.ndarray, lam: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame tails and tips of both pads, by hand: finger = Rz(lift) at (0.5, 0, 0), thumb at (0.6, 0.1, 0)."""
    rot = rpy_matrix([0, 0, lift]) @ PAD_ROTATION
    tails = np.stack([GRID @ rot.T + [0.5, 0, 0], GRID @ PAD_ROTATION.T + [0.6, 0.1, 0]])
    tips = np.stack([(GRID + lam * reading[0]) @ rot.T + [0.5, 0, 0],
                     (GRID + lam * reading[1]) @ PAD_ROTATION.T + [0.6, 0.1, 0]])
    return tails, tips
