"""Does the layout fit the pad, and do the walls hold? Refusals name the constraint and the numbers.

Run before any geometry is built (no CAD kernel needed). Each failure is a ConfigError whose
field is the setting to change (``layout``/``sensor.layout`` of the file the grid came from, or the
pad-file field) and whose text gives the measured value next to the limit, e.g.
``pad_4x4.yaml: layout: magnet 15 at (13.50, 13.50) mm leaves 0.75 mm of silicone to the pad's
side (pad.outline_mm 30.6 x 30.6); magnet.edge_margin_mm asks for 1 mm``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from vt_msgs_py.errors import ConfigError
from vt_pad_mold.config import PadSpec
from vt_pad_mold.plan import MoldPlan, RoundedRect, make_plan


def _fail(spec: PadSpec, field: str, problem: str) -> ConfigError:
    return ConfigError(spec.source, field, problem)


def _layout_fail(spec: PadSpec, problem: str) -> ConfigError:
    return ConfigError(spec.layout.source, spec.layout.field, problem)


def _check_outline(spec: PadSpec, plan: MoldPlan) -> None:
    o = plan.outline
    if o.r > min(o.hx, o.hy):
        raise _fail(spec, 'pad.corner_radius_mm', f'{o.r:g} mm is more than half the outline '
                    f'({o.size[0]:g} x {o.size[1]:g} mm)')
    if plan.draft_offset >= min(o.hx, o.hy) / 2:
        raise _fail(spec, 'mold.draft_deg', f'{spec.mold.draft_deg:g} deg narrows the first pour by '
                    f'{plan.draft_offset:.2f} mm per side, too much for the outline')


def _check_magnets(spec: PadSpec, plan: MoldPlan) -> None:
    """Cavities inside the outline with ``edge_margin`` to spare, ``min_web`` apart, and blind."""
    o, r, mag = plan.outline, plan.cavity_mouth_r, spec.magnet
    # the first pour's interface face is draft_offset narrower than the pad: measure from there
    inner = o.offset(-plan.draft_offset)
    gaps = -inner.sdf(plan.magnets_xy) - r
    for i in np.flatnonzero(gaps < mag.edge_margin_mm - 1e-9)[:1]:
        x, y = plan.magnets_xy[i]
        raise _layout_fail(spec, f"magnet {i} at ({x:.2f}, {y:.2f}) mm leaves {gaps[i]:.2f} mm of silicone to "
                           f"the pad's side (pad.outline_mm {o.size[0]:g} x {o.size[1]:g}, cavity "
                           f'diameter {2 * r:.2f} mm); magnet.edge_margin_mm asks for {mag.edge_margin_mm:g} mm')
    xy = plan.magnets_xy
    for i, j in itertools.combinations(range(len(xy)), 2):
        distance = float(np.hypot(*(xy[i] - xy[j])))
        web = distance - 2 * r
        if web < mag.min_web_mm - 1e-9:
            raise _layout_fail(spec, f'magnets {i} and {j} are {distance:.2f} mm apart centre to centre, leaving '
                               f'{web:.2f} mm of silicone between their {2 * r:.2f} mm cavities; '
                               f'magnet.min_web_mm asks for {mag.min_web_mm:g} mm')
    under = plan.first_pour - plan.magnet_height
    if under < mag.min_floor_mm - 1e-9:
        raise _fail(spec, 'magnet.seat_depth_mm', f'seat depth {mag.seat_depth_mm:g} mm + magnet height '
                    f'{mag.height_mm:g} mm leaves {under:.2f} mm of silicone under the cavities in a '
                    f'{spec.pad.thickness_mm:g} mm pad; magnet.min_floor_mm asks for {mag.min_floor_mm:g} mm')


def _check_holes(spec: PadSpec, field: str, holes: np.ndarray, hole_r: float, inside: RoundedRect,
                 keep_clear: RoundedRect | None, clear_by: float, what: str, region: str = '') -> None:
    """Holes must sit ``min_wall`` inside ``inside`` and ``clear_by`` outside ``keep_clear``."""
    wall = spec.mold.min_wall_mm
    to_edge = -inside.sdf(holes) - hole_r
    if to_edge.min() < wall - 1e-9:
        raise _fail(spec, field, f'{what} holes (diameter {2 * hole_r:g} mm) leave {to_edge.min():.2f} mm to the '
                    f'outer edge; mold.min_wall_mm asks for {wall:g} mm')
    if keep_clear is not None:
        gap = keep_clear.sdf(holes) - clear_by
        if gap.min() < -1e-9:
            raise _fail(spec, field, f'{what} holes come {-gap.min():.2f} mm too close to the '
                        f'{keep_clear.size[0]:.2f} x {keep_clear.size[1]:.2f} mm {region}')


def _check_molds(spec: PadSpec, plan: MoldPlan) -> None:
    mold, wall = spec.mold, spec.mold.min_wall_mm
    for key in ('wall_mm', 'floor_mm'):
        value = getattr(mold, key)
        if value < wall - 1e-9:
            raise _fail(spec, f'mold.{key}', f'{value:g} mm is thinner than mold.min_wall_mm ({wall:g} mm)')
    if mold.headroom_mm - mold.fill_line_height_mm < wall - 1e-9:
        raise _fail(spec, 'mold.headroom_mm', f'{mold.headroom_mm:g} mm above the fill line leaves '
                    f'{mold.headroom_mm - mold.fill_line_height_mm:.2f} mm of wall over the '
                    f'{mold.fill_line_height_mm:g} mm groove; mold.min_wall_mm asks for {wall:g} mm')
    if mold.flange_mm - mold.fill_line_depth_mm < wall - 1e-9:
        raise _fail(spec, 'mold.flange_mm', f'{mold.flange_mm:g} mm leaves '
                    f'{mold.flange_mm - mold.fill_line_depth_mm:.2f} mm behind the fill-line groove')
    hole_r = max(plan.screw_pilot_r, plan.screw_clearance_r)
    _check_holes(spec, 'mold.flange_mm', plan.mold23_holes, hole_r, plan.mold23_outline,
                 plan.outline.offset(mold.fill_line_depth_mm), hole_r + wall, 'Molds 2/3 clamp',
                 'cavity with its fill-line groove (need mold.min_wall_mm between)')


def _check_spacer(spec: PadSpec, plan: MoldPlan) -> None:
    spc, wall = spec.spacer, spec.mold.min_wall_mm
    needed = spc.component_height_mm + spc.component_clearance_mm
    if spc.thickness_mm - spc.skin_mm < needed - 1e-9:
        raise _fail(spec, 'spacer.thickness_mm', f'{spc.thickness_mm:g} mm minus the {spc.skin_mm:g} mm skin leaves '
                    f'{spc.thickness_mm - spc.skin_mm:.2f} mm over the components; they need {needed:g} mm '
                    '(spacer.component_height_mm + spacer.component_clearance_mm)')
    ko, so = plan.keepout, plan.spacer_outline
    corners = np.array([[ko.cx + i * ko.hx, ko.cy + j * ko.hy] for i in (-1, 1) for j in (-1, 1)])
    # the pocket's rounded corners sit ko.r inside its bounding box
    margin = -so.sdf(corners) - (math.sqrt(2) - 1) * ko.r
    if margin.min() < wall - 1e-9:
        raise _fail(spec, 'spacer.keepout_margin_mm', f'the {ko.size[0]:.2f} x {ko.size[1]:.2f} mm component pocket '
                    f'leaves {margin.min():.2f} mm of wall in the {so.size[0]:g} x {so.size[1]:g} mm spacer; '
                    f'mold.min_wall_mm asks for {wall:g} mm')
    _check_holes(spec, 'spacer.screw_inset_mm', plan.spacer_holes, plan.spacer_hole_r, so, plan.outline,
                 plan.spacer_head_r, 'spacer screw', 'pad outline (their heads, spacer.screw_head_mm, must clear it)')
    _check_holes(spec, 'spacer.keepout_margin_mm', plan.spacer_holes, plan.spacer_hole_r, so, ko,
                 plan.spacer_hole_r + wall, 'spacer screw', 'component pocket (need mold.min_wall_mm between)')


def check_fit(spec: PadSpec) -> MoldPlan:
    """Refuse a pad whose layout does not fit its outline or whose walls do not hold; return its plan.

    :raises ConfigError: the first violated constraint, naming the field to change and the numbers.
    """
    plan = make_plan(spec)
    _check_outline(spec, plan)
    _check_magnets(spec, plan)
    _check_molds(spec, plan)
    _check_spacer(spec, plan)
    return plan
