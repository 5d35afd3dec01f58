"""Every derived dimension of the molds and spacer, in one place, without a CAD kernel.

The fit checks, the solid builder and the casting sheet all read this plan, so they cannot
disagree about where a wall or a hole is. Units are millimetres in the **stack frame**: x, y are
the pad frame's (DESIGN.md: origin at the pad centre, x towards the fingertip), z = 0 is the pad's
contact surface and the pad occupies ``-thickness <= z <= 0``:

* the first pour (base layer, magnet cavities opening upwards) fills ``-T <= z <= -s``
  (``s = magnet.seat_depth_mm``), magnets sit in ``-s-h <= z <= -s``;
* the second pour covers them up to the fill line, ``z = 0``;
* the spacer sits under the pad, ``-T-t_spacer <= z <= -T``, on the PCB.

Mold 1 casts the first pour upside down, so its pins, seen from above on the print bed, sit at
``(x, -y)``; each part's print pose is the stack-frame solid turned and lifted onto z = 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_pad_mold.config import PadSpec


@dataclasses.dataclass(frozen=True)
class RoundedRect:
    """An axis-aligned rectangle with rounded corners: centre, half sizes and corner radius (mm)."""

    cx: float
    cy: float
    hx: float
    hy: float
    r: float

    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (mm) of (N, 2) points to the outline: negative inside."""
        p = np.abs(np.asarray(points, dtype=float).reshape(-1, 2) - (self.cx, self.cy))
        q = p - (self.hx - self.r, self.hy - self.r)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0) - self.r

    def offset(self, delta: float) -> RoundedRect:
        """Grown by ``delta`` (shrunk if negative); the corner radius follows, never below zero."""
        return RoundedRect(self.cx, self.cy, self.hx + delta, self.hy + delta, max(self.r + delta, 0.0))

    @property
    def size(self) -> tuple[float, float]:
        return (2 * self.hx, 2 * self.hy)

    @property
    def area(self) -> float:
        """Exact area (mm^2) of the rounded rectangle."""
        return 4 * self.hx * self.hy - (4 - np.pi) * self.r**2


@dataclasses.dataclass(frozen=True)
class MoldPlan:
    """Derived geometry of one pad (stack frame, mm); built by :func:`make_plan`."""

    outline: RoundedRect
    thickness: float
    seat_depth: float
    first_pour: float
    magnet_height: float
    magnet_radius: float
    #: (N, 2) magnet centres, pad frame x-y (mm), taxel order.
    magnets_xy: np.ndarray
    cavity_floor_r: float
    cavity_mouth_r: float
    #: per-side narrowing of the first pour from its bottom face to its interface face.
    draft_offset: float
    mold1_outline: RoundedRect
    mold1_floor: float
    mold23_outline: RoundedRect
    #: (4, 2) clamp-screw centres of Molds 2 and 3.
    mold23_holes: np.ndarray
    mold2_floor: float
    mold3_top: float
    fill_line_height: float
    fill_line_depth: float
    screw_pilot_r: float
    screw_clearance_r: float
    spacer_outline: RoundedRect
    spacer_holes: np.ndarray
    spacer_hole_r: float
    spacer_head_r: float
    spacer_thickness: float
    spacer_skin: float
    keepout: RoundedRect
    segments: int

    @property
    def z_bottom(self) -> float:
        """Pad bottom face (bonded to the spacer)."""
        return -self.thickness

    @property
    def z_interface(self) -> float:
        """Face between the pours, where the magnet cavities open."""
        return -self.seat_depth

    @property
    def z_magnet_floor(self) -> float:
        return -self.seat_depth - self.magnet_height

    def print_pose(self, part: str) -> np.ndarray:
        """4x4 transform from the stack frame to ``part``'s print pose (flat face on z = 0).

        Mold 1 and the spacer print upside down (rotation by pi about x): Mold 1 because it casts
        the first pour upside down, the spacer so its bonding face is the smooth bed face.
        """
        flip = np.diag([1.0, -1.0, -1.0, 1.0])
        lift = np.eye(4)
        if part == 'mold_1':
            lift[2, 3] = self.mold1_floor - self.seat_depth
            return lift @ flip
        if part == 'spacer':
            lift[2, 3] = -self.thickness
            return lift @ flip
        if part == 'mold_2':
            lift[2, 3] = self.thickness + self.mold2_floor
            return lift
        if part == 'mold_3':
            lift[2, 3] = self.seat_depth
            return lift
        return lift


def corner_points(rect: RoundedRect, inset: float) -> np.ndarray:
    """(4, 2) points ``inset`` mm inside each corner of ``rect``'s bounding box."""
    sx, sy = rect.hx - inset, rect.hy - inset
    return np.array([[rect.cx + i * sx, rect.cy + j * sy] for j in (-1, 1) for i in (-1, 1)])


def make_plan(spec: PadSpec) -> MoldPlan:
    """Derive every dimension from a pad file (no checks: see :func:`vt_pad_mold.checks.check_fit`)."""
    pad, mag, mold, spc = spec.pad, spec.magnet, spec.mold, spec.spacer
    outline = RoundedRect(0.0, 0.0, pad.outline_mm[0] / 2, pad.outline_mm[1] / 2, pad.corner_radius_mm)
    xy = spec.layout.xy_mm
    mold23 = RoundedRect(0.0, 0.0, outline.hx + mold.flange_mm, outline.hy + mold.flange_mm, mold.outer_radius_mm)
    spacer = RoundedRect(0.0, 0.0, outline.hx + spc.margin_mm, outline.hy + spc.margin_mm, spc.corner_radius_mm)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    keep = spc.keepout_margin_mm
    keepout = RoundedRect(float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2, float(hi[0] - lo[0]) / 2 + keep,
                          float(hi[1] - lo[1]) / 2 + keep, min(1.0, keep))
    return MoldPlan(
        outline=outline,
        thickness=pad.thickness_mm,
        seat_depth=mag.seat_depth_mm,
        first_pour=spec.first_pour_mm,
        magnet_height=mag.height_mm,
        magnet_radius=mag.diameter_mm / 2,
        magnets_xy=xy,
        cavity_floor_r=spec.cavity_floor_radius_mm,
        cavity_mouth_r=spec.cavity_mouth_radius_mm,
        draft_offset=spec.draft_offset_mm,
        mold1_outline=outline.offset(mold.wall_mm),
        mold1_floor=mold.floor_mm,
        mold23_outline=mold23,
        # on the diagonal beyond each outline corner, half-way across the flange
        mold23_holes=corner_points(mold23, mold.flange_mm / 2),
        mold2_floor=mold.floor_mm,
        mold3_top=mold.headroom_mm,
        fill_line_height=mold.fill_line_height_mm,
        fill_line_depth=mold.fill_line_depth_mm,
        screw_pilot_r=mold.screw_pilot_mm / 2,
        screw_clearance_r=mold.screw_clearance_mm / 2,
        spacer_outline=spacer,
        spacer_holes=corner_points(spacer, spc.screw_inset_mm),
        spacer_hole_r=spc.screw_hole_mm / 2,
        spacer_head_r=spc.screw_head_mm / 2,
        spacer_thickness=spc.thickness_mm,
        spacer_skin=spc.skin_mm,
        keepout=keepout,
        segments=mold.segments,
    )
