"""Check a pad file without building anything: does the layout fit the outline, do the walls hold?

Needs no CAD kernel. Prints the derived dimensions (first-pour thickness, cavity sizes, the
tightest margins) or fails with the violated constraint, its field and its numbers.

Example::

    vt-mold check config/pad/pad_3x3.yaml --rig config/rig/xarm7_d435.yaml
"""

from __future__ import annotations

import argparse

import numpy as np

from vt_pad_mold.checks import check_fit
from vt_pad_mold.cli.common import add_pad_arguments
from vt_pad_mold.config import load_pad


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_pad_arguments(parser)


def run(args: argparse.Namespace) -> int:
    spec = load_pad(args.pad, args.rig)
    plan = check_fit(spec)
    inner = plan.outline.offset(-plan.draft_offset)
    edge = float((-inner.sdf(plan.magnets_xy) - plan.cavity_mouth_r).min())
    xy = plan.magnets_xy
    pair = np.linalg.norm(xy[:, None] - xy[None, :], axis=2) + np.eye(len(xy)) * 1e9
    web = float(pair.min() - 2 * plan.cavity_mouth_r) if len(xy) > 1 else float('inf')
    lines = [
        f'{spec.source}: OK, {spec.layout.describe()} from {spec.layout.source}: {spec.layout.field}',
        f'pad {plan.outline.size[0]:g} x {plan.outline.size[1]:g} x {plan.thickness:g} mm; first pour '
        f'{plan.first_pour:g} mm, second pour {plan.seat_depth:g} mm over the magnets',
        f'cavities: diameter {2 * plan.cavity_floor_r:.3f} mm at the floor, {2 * plan.cavity_mouth_r:.3f} mm at the mouth, '
        f'{plan.magnet_height:g} mm deep, {plan.first_pour - plan.magnet_height:g} mm of silicone under them',
        f'tightest: {edge:.2f} mm cavity to side (>= {spec.magnet.edge_margin_mm:g}), '
        f'{web:.2f} mm between cavities (>= {spec.magnet.min_web_mm:g})',
    ]
    print('\n'.join(lines))  # noqa: T201 - the report is this command's output
    return 0
