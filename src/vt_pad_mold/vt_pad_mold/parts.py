"""The solids: three casting molds, the spacer, and reference bodies of the cast pad (stack frame, mm).

Casting sequence (paper Appendix B, l. 947-989) and the part that serves each step:

1. **Mold 1** casts the first pour, upside down: an open tray whose floor carries one pin per
   magnet, so the cured base layer has a blind cavity at every layout position. Fill to the rim
   and scrape level: the rim height *is* the first-pour thickness. Walls and pins have draft.
2. **Mold 2** is the seat: a block with a pocket the first pour drops into, cavities up, on a
   full floor so the magnets can be pressed in (l. 980-984).
3. **Mold 3** is the frame that closes the secondary mold above the seat, screwed to Mold 2 at
   the four corners; its inside wall carries the fill-line groove whose lower edge is the pad
   surface (l. 985-986, "until it reaches the fill line"). Together the two halves enclose exactly
   the pad body; the split lets the half-cured layer be laid in and pressed before closing.
4. **Spacer**: the PLA plate the pad is bonded to, with a pocket over the PCB's surface-mount
   parts and M2 screw holes outside the pad (l. 957-959, l. 1005-1008).

Solids are built in the stack frame of :mod:`vt_pad_mold.plan`; :meth:`Part.print_solid` is the
print pose that goes into the STL.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from vt_pad_mold.cad import checked, cylinder, prism, require_cad, stacked_hull, transformed, union
from vt_pad_mold.checks import check_fit
from vt_pad_mold.config import PadSpec
from vt_pad_mold.plan import MoldPlan

if TYPE_CHECKING:
    from manifold3d import Manifold

#: Extra length (mm) of cutting tools beyond the faces they open, so no boolean is coplanar.
_EPS = 0.5

PRINTED = ('mold_1', 'mold_2', 'mold_3', 'spacer')
REFERENCE = ('pad', 'first_pour', 'second_pour', 'magnets')
TITLES = {
    'mold_1': 'Mold 1 - first pour, magnet pins',
    'mold_2': 'Mold 2 - seat (secondary mold, lower half)',
    'mold_3': 'Mold 3 - frame with fill line (upper half)',
    'spacer': 'Spacer - PCB offset, M2 holes',
    'pad': 'Cast pad body (both pours and magnets)',
    'first_pour': 'First pour (base layer with cavities)',
    'second_pour': 'Second pour (top layer)',
    'magnets': 'Magnets',
}


@dataclasses.dataclass(frozen=True)
class Part:
    """One solid in the stack frame and the transform to its print pose."""

    name: str
    title: str
    solid: Manifold
    #: 4x4 stack frame -> print pose (identity for reference bodies, which are not printed).
    print_matrix: np.ndarray
    printed: bool

    def print_solid(self) -> Manifold:
        return transformed(self.solid, self.print_matrix)


@dataclasses.dataclass(frozen=True)
class PadParts:
    """Everything :func:`build_parts` makes for one pad file."""

    spec: PadSpec
    plan: MoldPlan
    parts: dict[str, Part]

    def __getitem__(self, name: str) -> Part:
        return self.parts[name]

    def volumes_mm3(self) -> dict[str, float]:
        return {name: float(part.solid.volume()) for name, part in self.parts.items()}


def _pins(plan: MoldPlan, z_tip: float, z_root: float, r_tip: float, r_root: float) -> list[Manifold]:
    return [cylinder(x, y, z_tip, z_root, r_tip, r_root, plan.segments) for x, y in plan.magnets_xy]


def _holes(plan: MoldPlan, points: np.ndarray, radius: float, z0: float, z1: float) -> list[Manifold]:
    return [cylinder(x, y, z0 - _EPS, z1 + _EPS, radius, radius, plan.segments) for x, y in points]


def first_pour_cavity(plan: MoldPlan) -> Manifold:
    """Mold 1's pocket: the full outline at the pad bottom (its open rim), ``draft_offset`` narrower at the floor.

    It continues straight down ``_EPS`` past the rim so the rim is cut cleanly, and its ring at the
    rim is exactly the pad outline, so the first pour's bottom face is the pad's.
    """
    rings = [(plan.outline, plan.z_bottom - _EPS), (plan.outline, plan.z_bottom),
             (plan.outline.offset(-plan.draft_offset), plan.z_interface)]
    return stacked_hull(rings, plan.segments)


def build_mold_1(plan: MoldPlan) -> tuple[Manifold, Manifold]:
    """Mold 1 and the first pour it casts (the cavity minus the pins), both in the stack frame."""
    cavity = first_pour_cavity(plan)
    top = plan.z_interface + plan.mold1_floor
    block = prism(plan.mold1_outline, plan.z_bottom, top, plan.segments)
    # pins grow from the floor (z_interface) down to the cavity floor; tip = magnet + clearance
    slope = (plan.cavity_mouth_r - plan.cavity_floor_r) / plan.magnet_height
    pins = union(_pins(plan, plan.z_magnet_floor, plan.z_interface + _EPS, plan.cavity_floor_r,
                       plan.cavity_mouth_r + _EPS * slope))
    mold = (block - cavity) + pins
    first_pour = cavity.trim_by_plane((0.0, 0.0, 1.0), plan.z_bottom) - pins
    return checked(mold, 'mold_1'), checked(first_pour, 'first_pour')


def build_mold_2(plan: MoldPlan) -> Manifold:
    """The seat: block under the pad, pocket = the pad outline up to the pour interface, pilot holes."""
    z0, z1 = plan.z_bottom - plan.mold2_floor, plan.z_interface
    block = prism(plan.mold23_outline, z0, z1, plan.segments)
    pocket = prism(plan.outline, plan.z_bottom, z1 + _EPS, plan.segments)
    holes = union(_holes(plan, plan.mold23_holes, plan.screw_pilot_r, z0, z1))
    return checked(block - pocket - holes, 'mold_2')


def build_mold_3(plan: MoldPlan) -> Manifold:
    """The frame: opening = the pad outline from the interface to the rim, fill-line groove at z = 0."""
    z0, z1 = plan.z_interface, plan.mold3_top
    block = prism(plan.mold23_outline, z0, z1, plan.segments)
    opening = prism(plan.outline, z0 - _EPS, z1 + _EPS, plan.segments)
    groove = prism(plan.outline.offset(plan.fill_line_depth), 0.0, plan.fill_line_height, plan.segments)
    holes = union(_holes(plan, plan.mold23_holes, plan.screw_clearance_r, z0, z1))
    return checked(block - opening - groove - holes, 'mold_3')


def build_spacer(plan: MoldPlan) -> Manifold:
    """The spacer under the pad: component pocket from the PCB side, M2 holes at the corners."""
    z0, z1 = plan.z_bottom - plan.spacer_thickness, plan.z_bottom
    plate = prism(plan.spacer_outline, z0, z1, plan.segments)
    pocket_top = z1 - plan.spacer_skin if plan.spacer_skin > 0 else z1 + _EPS
    pocket = prism(plan.keepout, z0 - _EPS, pocket_top, plan.segments)
    holes = union(_holes(plan, plan.spacer_holes, plan.spacer_hole_r, z0, z1))
    return checked(plate - pocket - holes, 'spacer')


def build_reference(plan: MoldPlan, first_pour: Manifold) -> dict[str, Manifold]:
    """The cast pad: its body (the secondary mold's cavity), the magnets, and the second pour between."""
    pad = prism(plan.outline, plan.z_bottom, 0.0, plan.segments)
    magnets = union(_pins(plan, plan.z_magnet_floor, plan.z_interface, plan.magnet_radius, plan.magnet_radius))
    second = pad - first_pour - magnets
    return {'pad': checked(pad, 'pad'), 'second_pour': checked(second, 'second_pour'),
            'magnets': checked(magnets, 'magnets')}


def build_parts(spec: PadSpec) -> PadParts:
    """Check the fit, then build every part of one pad.

    :raises ConfigError: the layout does not fit the outline or a wall is too thin (see checks).
    :raises CadUnavailableError: the optional 'cad' extra is missing.
    :raises GeometryError: the kernel produced an invalid solid.
    """
    plan = check_fit(spec)
    require_cad()
    mold_1, first_pour = build_mold_1(plan)
    solids = {'mold_1': mold_1, 'mold_2': build_mold_2(plan), 'mold_3': build_mold_3(plan),
              'spacer': build_spacer(plan), 'first_pour': first_pour, **build_reference(plan, first_pour)}
    parts = {}
    for name in PRINTED + REFERENCE:
        printed = name in PRINTED
        matrix = plan.print_pose(name) if printed else np.eye(4)
        parts[name] = Part(name, TITLES[name], solids[name], matrix, printed)
    return PadParts(spec, plan, parts)
