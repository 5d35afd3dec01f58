"""From simulated pad forces to what a magnetometer pad would report: microtesla, then int16 counts.

A pad of the Visible Touch sensor reports the magnetic flux at each chip: a resting field (the
embedded magnet and the environment, different per chip and axis) plus a deflection that grows
monotonically with the load on the elastomer above it. This model is deliberately simple and
linear in the kernel-weighted force of :mod:`vt_sim.contacts`:

``B_pad = baseline + [shear_gain * f_x, shear_gain * f_y, normal_gain * f_z] + noise``

in pad axes, turned into the chip's axes with the rig file's ``axes`` (pad = axes @ chip, so
chip = axes^T @ pad), then into counts (``round(B * counts_per_microtesla)``, int16, saturating,
with the frame's saturated flag). Through the real driver (``counts * counts_to_microtesla`` minus
the resting baseline; the defaults here match the driver's ``counts_to_microtesla: 1.0``) the sim
gives baseline-subtracted readings of 400-550 microtesla per taxel for the demo's 11 N grasp
(the driver's own fake device presses with 900 counts), with the paper's sign: pressing = +z.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from vt_overlay.rig import PadConfig

INT16_MIN, INT16_MAX = -32768, 32767


@dataclasses.dataclass(frozen=True)
class ResponseConfig:
    """Gains and chip properties of the simulated magnetometer pads.

    :param normal_gain: microtesla of z deflection per newton of kernel-weighted normal force.
    :param shear_gain: microtesla of x/y deflection per newton of tangential force.
    :param noise: standard deviation of the per-sample noise, microtesla.
    :param baseline_z: mean resting field along the pad normal, microtesla (the magnet above the chip).
    :param baseline_spread: standard deviation of the per-channel resting offsets, microtesla.
    :param counts_per_microtesla: the chip's scale; the driver's ``counts_to_microtesla`` must be its inverse.
    :param seed: fixes the resting offsets and the noise sequence (reproducible runs).
    """

    normal_gain: float = 300.0
    shear_gain: float = 400.0
    noise: float = 2.0
    baseline_z: float = 600.0
    baseline_spread: float = 150.0
    counts_per_microtesla: float = 1.0
    seed: int = 0


class MagneticResponse:
    """Turns ``(P, N, 3)`` pad-frame forces into chip-axis microtesla and int16 counts.

    :param pads: the rig's pads (for their chip-to-pad ``axes``).
    :param taxels: taxels per pad ``N``.
    """

    def __init__(self, pads: Sequence[PadConfig], taxels: int, config: ResponseConfig | None = None) -> None:
        self.config = config or ResponseConfig()
        cfg = self.config
        if not cfg.counts_per_microtesla > 0:
            raise ValueError(f'counts_per_microtesla must be positive, got {cfg.counts_per_microtesla!r}')
        self.rng = np.random.default_rng(cfg.seed)
        self.axes = np.stack([np.asarray(p.axes, dtype=float) for p in pads])  # (P, 3, 3): pad = A @ chip
        self.gains = np.array([cfg.shear_gain, cfg.shear_gain, cfg.normal_gain])
        baseline_pad = self.rng.normal(0.0, cfg.baseline_spread, size=(len(pads), taxels, 3))
        baseline_pad[..., 2] += cfg.baseline_z
        self.baseline = self._to_chip(baseline_pad)

    def _to_chip(self, pad_values: np.ndarray) -> np.ndarray:
        # chip = A^T @ pad for every taxel: einsum over the pad-axis index.
        return np.einsum('pji,pnj->pni', self.axes, pad_values)

    def deflection(self, forces: np.ndarray) -> np.ndarray:
        """Noise-free field change in **pad** axes, microtesla, for ``(P, N, 3)`` forces in newtons."""
        return np.asarray(forces, dtype=float) * self.gains

    def microtesla(self, forces: np.ndarray, noise: bool = True) -> np.ndarray:
        """``(P, N, 3)`` chip-axis field (resting baseline included), microtesla."""
        field = self.baseline + self._to_chip(self.deflection(forces))
        if noise and self.config.noise > 0:
            field = field + self.rng.normal(0.0, self.config.noise, size=field.shape)
        return field

    def counts(self, forces: np.ndarray, noise: bool = True) -> tuple[np.ndarray, bool]:
        """``(P, N, 3)`` int16 counts and whether any channel saturated (clipped to int16)."""
        raw = np.rint(self.microtesla(forces, noise) * self.config.counts_per_microtesla)
        saturated = bool(np.any(raw < INT16_MIN) or np.any(raw > INT16_MAX))
        return np.clip(raw, INT16_MIN, INT16_MAX).astype(np.int16), saturated
