"""Per-taxel contact readings from MuJoCo's contact array, as the paper did on LIBERO.

For every active contact that involves a pad geom, :func:`mujoco.mj_contactForce` gives the
force in the contact frame; it is turned into the force **the pad exerts on the other body**,
expressed in the pad frame (rig file: origin at the contact-surface centre, z = outward normal,
x = towards the fingertip), and spread onto the taxels with a Gaussian kernel of the in-plane
distance between where the force acts and each taxel (an elastomer spreads a load over about
its thickness; the sensor's is ~4 mm, so sigma defaults to half the 9 mm pitch: a point load
on a taxel reads exp(-2) = 13.5 % on its grid neighbours and nothing two taxels away).

Where the force acts: MuJoCo reports a flat face-on-face contact as the corners of the overlap
polygon, which would light up only the pad's corner taxels. So the contacts of one pad with one
other geom are treated as one patch: one point stays a point, two points a line, three or more
the convex polygon they span, sampled on a 1.5 mm grid; each sample carries the
inverse-distance-weighted force of the reported points, scaled so the patch's total force is
exactly the sum MuJoCo reports. A tilted object therefore still reads more where it presses harder.

Sign convention (documented in the README): pressing an object onto a pad gives a **positive z**
reading (the pad pushes the object outwards, along +z), so the overlay's arrow
``p_i + lambda * s_i`` points out of the pad into the object. Tangential components are the
friction the pad applies to the object: holding a box against gravity with the fingers pointing
down reads -x (towards the wrist, upwards), opposing the load.

Output: ``(P, N, 3)`` float64 newtons (kernel-weighted), pad order of the rig file.
"""

from __future__ import annotations

import mujoco
import numpy as np

from vt_sim.model import SimRig

#: Patch sampling step, metres.
PATCH_STEP = 0.0015


class ContactExtractor:
    """Maps the current MuJoCo contacts onto the rig's taxels.

    :param sim: the simulated rig (its pads, taxel layout and MuJoCo state).
    :param sigma: kernel width in metres (default: half the layout's taxel pitch).
    """

    def __init__(self, sim: SimRig, sigma: float | None = None) -> None:
        self.sim = sim
        self.positions = np.asarray(sim.rig.sensor.positions, dtype=float)
        if sigma is None:
            sigma = _pitch(self.positions) / 2
        if not sigma > 0:
            raise ValueError(f'sigma must be positive metres, got {sigma!r}')
        self.sigma = float(sigma)
        self._pad_of_geom = {int(g): p for p, g in enumerate(sim.pad_geoms)}
        self._force = np.zeros(6)
        self.shape = (len(sim.pad_names), len(self.positions), 3)

    def contacts(self) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """Every pad contact now: ``(pad, other geom, point in pad frame (m), force on the other geom in pad frame (N))``."""
        model, data = self.sim.model, self.sim.data
        found = []
        for i in range(data.ncon):
            contact = data.contact[i]
            pairs = ((int(contact.geom1), int(contact.geom2), 1.0), (int(contact.geom2), int(contact.geom1), -1.0))
            for geom, other, sign in pairs:
                pad = self._pad_of_geom.get(geom)
                if pad is None:
                    continue
                mujoco.mj_contactForce(model, data, i, self._force)
                # Contact frame rows: normal (geom1 -> geom2), two tangents; the force acts on geom2.
                frame = contact.frame.reshape(3, 3)
                on_other = sign * (frame.T @ self._force[:3])
                site = self.sim.pad_sites[pad]
                rotation = data.site_xmat[site].reshape(3, 3)
                point = rotation.T @ (contact.pos - data.site_xpos[site])
                found.append((pad, other, point, rotation.T @ on_other))
        return found

    def readings(self) -> np.ndarray:
        """``(P, N, 3)`` kernel-weighted pad-frame forces in newtons (a fresh array)."""
        out = np.zeros(self.shape)
        patches: dict[tuple[int, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        for pad, other, point, force in self.contacts():
            patches.setdefault((pad, other), []).append((point[:2], force))
        two_sigma_sq = 2.0 * self.sigma**2
        for (pad, _), items in patches.items():
            points = np.array([p for p, _ in items])
            forces = np.array([f for _, f in items])
            samples, sample_forces = spread_patch(points, forces)
            d2 = np.sum((self.positions[:, None, :2] - samples[None, :, :]) ** 2, axis=2)  # (N, S)
            out[pad] += np.exp(-d2 / two_sigma_sq) @ sample_forces
        return out

    def total_force(self) -> np.ndarray:
        """``(P, 3)`` summed contact force on other bodies from each pad (pad frame, newtons, no kernel)."""
        total = np.zeros((self.shape[0], 3))
        for pad, _, _, force in self.contacts():
            total[pad] += force
        return total


def spread_patch(points: np.ndarray, forces: np.ndarray, step: float = PATCH_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Where one contact patch's force acts: sample points ``(S, 2)`` and their forces ``(S, 3)``.

    :param points: ``(K, 2)`` reported contact points in the pad plane, metres.
    :param forces: ``(K, 3)`` their forces, newtons; the samples' forces sum to ``forces.sum(0)``.
    """
    total = forces.sum(axis=0)
    if len(points) == 1:
        return points, forces
    hull = _convex_hull(points)
    if len(hull) >= 3 and _area(hull) > step * step:
        lo, hi = hull.min(axis=0), hull.max(axis=0)
        xs = np.arange(lo[0] + step / 2, hi[0], step)
        ys = np.arange(lo[1] + step / 2, hi[1], step)
        grid = np.stack(np.meshgrid(xs, ys, indexing='ij'), axis=-1).reshape(-1, 2)
        samples = grid[_inside(hull, grid)]
    else:  # a line contact: sample the segment between the two farthest points
        d2 = np.sum((points[:, None] - points[None]) ** 2, axis=2)
        i, j = np.unravel_index(np.argmax(d2), d2.shape)
        count = max(2, int(np.sqrt(d2[i, j]) / step) + 1)
        samples = points[i] + np.linspace(0.0, 1.0, count)[:, None] * (points[j] - points[i])
    if len(samples) == 0:
        return points, forces
    # Inverse-distance weights of the reported points (their forces shape the pressure field) ...
    d2 = np.sum((samples[:, None, :] - points[None, :, :]) ** 2, axis=2) + (step / 4) ** 2
    weights = 1.0 / d2
    weights /= weights.sum(axis=1, keepdims=True)
    shaped = weights @ forces  # (S, 3)
    # ... scaled per axis so that the patch carries exactly the reported total.
    sums = shaped.sum(axis=0)
    safe = np.abs(sums) > 1e-12
    factor = np.where(safe, total / np.where(safe, sums, 1.0), 0.0)
    return samples, shaped * factor + np.where(safe, 0.0, total / len(samples))


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices of 2-D points (Andrew's monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _area(hull: np.ndarray) -> float:
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _inside(hull: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Mask of ``points`` inside (or on) the counter-clockwise convex ``hull``."""
    edges = np.roll(hull, -1, axis=0) - hull
    rel = points[:, None, :] - hull[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= -1e-12, axis=1)


def _pitch(positions: np.ndarray) -> float:
    """Smallest distance between two taxels (the grid pitch), or 9 mm for a single taxel."""
    if len(positions) < 2:
        return 0.009
    diff = positions[:, None, :] - positions[None, :, :]
    dist = np.sqrt(np.sum(diff**2, axis=2))
    return float(np.min(dist[dist > 1e-9]))
