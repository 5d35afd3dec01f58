"""Contact extraction: the right taxels, the right sign, the right size; and the counts the driver gets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vt_sensor_driver.normalization import Normalizer
from vt_sim.config import ObjectConfig, SimConfig
from vt_sim.contacts import ContactExtractor
from vt_sim.model import SimRig
from vt_sim.response import MagneticResponse, ResponseConfig
from vt_sim.scripted import run_grasp_and_lift

PRESS_N = 3.0


def _press(sim: SimRig, pad: str, xy: tuple[float, float], force: float = PRESS_N) -> ContactExtractor:
    """Hold a 6 mm cube against ``pad`` at pad-frame ``xy`` with ``force`` newtons along -z (into the pad)."""
    half = sim.config.object.half_size[0]
    pad_pose = sim.pad_pose(pad)
    cube = pad_pose.copy()
    cube[:3, 3] = pad_pose[:3, :3] @ np.array([xy[0], xy[1], half + 2e-4]) + pad_pose[:3, 3]
    sim.set_object_pose(cube)
    mass = sim.model.body_mass[sim.object_body]
    push = -pad_pose[:3, 2] * force + np.array([0.0, 0.0, mass * 9.81])  # base = world here
    sim.data.xfrc_applied[sim.object_body, :3] = push
    sim.step(400)
    return ContactExtractor(sim)


@pytest.fixture
def small_cube_sim(rig_file) -> SimRig:
    config = SimConfig(object=ObjectConfig(half_size=(0.003, 0.003, 0.003), mass=0.005, xy=(0.6, 0.4)))
    sim = SimRig.from_rig_file(rig_file, config)
    sim.set_gripper_target(0.0)
    return sim


def _expected_z(extractor: ContactExtractor, centre: np.ndarray, half: float, force: float) -> np.ndarray:
    """The documented model for a uniform square load: force times the kernel averaged over the face."""
    u = np.linspace(-half, half, 61)
    face = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2) + centre
    d2 = np.sum((extractor.positions[:, None, :2] - face[None]) ** 2, axis=2)
    return force * np.exp(-d2 / (2 * extractor.sigma**2)).mean(axis=1)


@pytest.mark.parametrize(('pad', 'taxel'), [('left', 2), ('left', 4), ('right', 6), ('right', 3)])
def test_a_press_reads_on_the_nearest_taxel_with_positive_z(small_cube_sim: SimRig, pad: str, taxel: int) -> None:
    sim = small_cube_sim
    positions = sim.rig.sensor.positions
    extractor = _press(sim, pad, (positions[taxel, 0], positions[taxel, 1]))
    readings = extractor.readings()
    p = sim.pad_names.index(pad)
    z = readings[p, :, 2]
    assert int(np.argmax(z)) == taxel
    half = sim.config.object.half_size[0]
    np.testing.assert_allclose(z, _expected_z(extractor, positions[taxel, :2], half, PRESS_N), atol=0.05 * PRESS_N)
    assert np.all(z > -1e-6)  # pressing never reads negative along the normal
    far = np.linalg.norm(positions[:, :2] - positions[taxel, :2], axis=1) > 0.015
    assert np.all(np.abs(readings[p][far]) < 0.01 * PRESS_N)
    assert np.allclose(readings[1 - p], 0.0)
    # Tangential components are small for a straight push; total force is the push.
    np.testing.assert_allclose(extractor.total_force()[p], [0.0, 0.0, PRESS_N], atol=0.1 * PRESS_N)


def test_an_off_grid_press_shares_between_the_nearest_taxels(small_cube_sim: SimRig) -> None:
    """Halfway between taxels 4 and 5 (x = 4.5 mm): both read the same, more than any other."""
    sim = small_cube_sim
    extractor = _press(sim, 'left', (0.0045, 0.0))
    z = extractor.readings()[0, :, 2]
    assert z[4] == pytest.approx(z[5], rel=0.05)
    assert min(z[4], z[5]) > 2 * np.max(np.delete(z, [4, 5]))


def test_a_tilted_press_reads_more_where_it_presses_harder(small_cube_sim: SimRig) -> None:
    sim = small_cube_sim
    extractor = _press(sim, 'left', (0.0, 0.0))
    flat = extractor.readings()[0, :, 2]
    # Push off-centre: a torque about the pad's y axis loads the +x (fingertip) side of the face.
    pad_pose = sim.pad_pose('left')
    sim.data.xfrc_applied[sim.object_body, 3:] = pad_pose[:3, 1] * 0.004
    sim.step(200)
    tilted = extractor.readings()[0, :, 2]
    assert np.allclose(flat[[3, 5]], flat[3], rtol=0.05)
    assert tilted[5] > 1.2 * tilted[3]


def test_grasp_and_lift_reads_both_pads_with_the_documented_signs(sim: SimRig) -> None:
    extractor = ContactExtractor(sim)
    before = extractor.readings()
    result = run_grasp_and_lift(sim)
    assert result.lifted, f'object only {result.object_height:.3f} m up'
    assert np.allclose(before, 0.0)  # nothing touches the pads at home
    readings = extractor.readings()
    total = extractor.total_force()
    for p in range(2):
        assert np.all(readings[p, :, 2] > 0.2), readings[p, :, 2]  # a 40 mm face covers the whole pad
        assert 5.0 < total[p, 2] < 20.0  # the grip force of the servo
        # Fingers point down, gravity pulls the box towards the fingertips (+x): the pads hold it up (-x).
        weight = sim.model.body_mass[sim.object_body] * 9.81
        assert total[p, 0] == pytest.approx(-weight / 2, rel=0.2)
    np.testing.assert_allclose(readings[0], readings[1], atol=0.1 * readings.max())  # a centred grasp is symmetric


def test_counts_through_the_drivers_normalizer_are_baseline_subtracted_microtesla(sim: SimRig) -> None:
    config = ResponseConfig(noise=0.0)
    response = MagneticResponse(sim.rig.sensor.pads, 9, config)
    forces = np.zeros((2, 9, 3))
    normalizer = Normalizer((2, 9, 3), 1.0 / config.counts_per_microtesla, baseline_samples=5)
    for _ in range(5):
        counts, saturated = response.counts(forces)
        assert counts.dtype == np.int16 and not saturated
        normalizer.process(counts.astype(np.float64))
    forces[0, 4] = (0.5, -0.2, 2.0)
    raw, _ = normalizer.process(response.counts(forces)[0].astype(np.float64))
    expected = np.array([0.5 * config.shear_gain, -0.2 * config.shear_gain, 2.0 * config.normal_gain])
    np.testing.assert_allclose(raw[0, 4], expected, atol=1.0 / config.counts_per_microtesla)
    assert np.allclose(np.delete(raw.reshape(-1, 3), 4, axis=0), 0.0, atol=1.0)


def test_chip_axes_follow_the_rig_file(sim: SimRig) -> None:
    """A mirrored board (axes [x, -y, -z]) sends -z counts for a press; the overlay maps them back."""
    mirrored = dataclasses.replace(sim.rig.sensor.pads[0], axes=np.diag([1.0, -1.0, -1.0]))
    response = MagneticResponse([mirrored], 1, ResponseConfig(noise=0.0, baseline_spread=0.0, baseline_z=0.0))
    field = response.microtesla(np.array([[[0.0, 1.0, 2.0]]]))
    np.testing.assert_allclose(mirrored.axes @ field[0, 0], response.deflection(np.array([[[0.0, 1.0, 2.0]]]))[0, 0])
    assert field[0, 0, 2] < 0


def test_saturation_is_flagged_and_clipped(sim: SimRig) -> None:
    response = MagneticResponse(sim.rig.sensor.pads, 9, ResponseConfig(noise=0.0))
    counts, saturated = response.counts(np.full((2, 9, 3), 1e4))
    assert saturated
    assert counts.max() == 32767
