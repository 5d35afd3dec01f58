"""``vt-sim snapshot``: render every rig camera at the start pose (check camera placement and lighting).

Example::

    vt-sim snapshot -o out/sim_views --grasp   # also a frame with the gripper closed on the object
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import imageio.v3 as iio

from vt_msgs_py.errors import VtError
from vt_sim.cli import emit
from vt_sim.render import CameraRenderer
from vt_sim.scene import build_scene
from vt_sim.scripted import DEFAULT_SEGMENTS, run_grasp_and_lift


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='vt-sim snapshot', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', required=True, type=Path, help='folder for <camera>_<pose>.png')
    parser.add_argument('--rig', default='', help="rig file (default: the checkout's config/rig/sim_xarm7.yaml)")
    parser.add_argument('--grasp', action='store_true', help='also render after the scripted close (object held)')
    args = parser.parse_args(argv)
    try:
        sim, _ = build_scene(args.rig)
        cameras = CameraRenderer(sim)
    except VtError as error:
        emit(f'vt-sim snapshot: {error}', sys.stderr)
        return 1
    args.output.mkdir(parents=True, exist_ok=True)
    poses = [('start', None)] + ([('grasp', DEFAULT_SEGMENTS[:3])] if args.grasp else [])
    with cameras:
        for label, segments in poses:
            if segments is not None:
                run_grasp_and_lift(sim, segments)
            for name in cameras.names:
                path = args.output / f'{name}_{label}.png'
                iio.imwrite(path, cameras.render(name))
                emit(f'wrote {path}')
    return 0
