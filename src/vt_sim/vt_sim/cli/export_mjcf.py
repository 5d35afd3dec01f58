"""``vt-sim export-mjcf``: write the MuJoCo model the sim builds from a rig file (to inspect or view it).

Example::

    vt-sim export-mjcf -o out/vt_sim.xml && python -m mujoco.viewer --mjcf out/vt_sim.xml
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vt_msgs_py.errors import VtError
from vt_sim.cli import emit
from vt_sim.scene import build_scene


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='vt-sim export-mjcf', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', required=True, type=Path, help='MJCF XML file to write')
    parser.add_argument('--rig', default='', help="rig file (default: the checkout's config/rig/sim_xarm7.yaml)")
    args = parser.parse_args(argv)
    try:
        sim, _ = build_scene(args.rig)
    except VtError as error:
        emit(f'vt-sim export-mjcf: {error}', sys.stderr)
        return 1
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(sim.xml)
    emit(f'wrote {args.output} ({sim.model.nbody} bodies, {sim.model.njnt} joints, {sim.model.ngeom} geoms)')
    return 0
