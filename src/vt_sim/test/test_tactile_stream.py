"""Sim readings through real bytes: vt1 frames on a pty, read by the real DriverNode."""

from __future__ import annotations

import os
import time

import numpy as np

from vt_msgs_py.convert import stamp_to_ns, taxels_to_numpy
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor
from vt_sensor_driver.driver_node import DriverNode
from vt_sensor_driver.protocols.vt1 import Vt1Parser
from vt_sim.config import ObjectConfig, SimConfig
from vt_sim.model import SimRig
from vt_sim.response import ResponseConfig
from vt_sim.sim_node import SimNode
from vt_sim.tactile_stream import PtyTactileLink, TactileSampler, device_time_us, encode_sample


def test_frames_decode_to_the_sampled_counts_with_sim_device_time(sim: SimRig) -> None:
    sampler = TactileSampler(sim)
    parser = Vt1Parser(pads=2, taxels=9)
    frames, samples = b'', []
    for _ in range(3):
        sim.step(10)
        samples.append(sampler.sample())
        frames += encode_sample(samples[-1], seq=len(samples) - 1)
    decoded = parser.feed(frames)
    assert [d.seq for d in decoded] == [0, 1, 2]
    for got, sent in zip(decoded, samples, strict=True):
        np.testing.assert_array_equal(got.readings, sent.counts)
        assert got.device_time_us == device_time_us(sent.sim_time_s) == round(sent.sim_time_s * 1e6)
    assert parser.stats.rejected.total() == 0


def test_the_pty_link_carries_frames_to_a_reader(sim: SimRig, tmp_path) -> None:
    sampler = TactileSampler(sim)
    link_path = str(tmp_path / 'pads')
    with PtyTactileLink(2, 9, link=link_path) as link:
        assert os.path.islink(link_path)
        fd = os.open(link_path, os.O_RDONLY | os.O_NOCTTY)
        try:
            for _ in range(4):
                assert link.send(sampler.sample())
            data = b''
            while len(data) < 4 * 124:
                data += os.read(fd, 4096)
        finally:
            os.close(fd)
    assert not os.path.exists(link_path)
    assert [s.seq for s in Vt1Parser(2, 9).feed(data)] == [0, 1, 2, 3]


def test_the_real_driver_publishes_the_sims_press_as_positive_z_microtesla(rig_file, tmp_path) -> None:
    """Baseline at rest, then a 3 N press on the left pad's centre taxel, all through the pty."""
    sim = SimRig.from_rig_file(rig_file, SimConfig(object=ObjectConfig(half_size=(0.003, 0.003, 0.003),
                                                                         mass=0.005, xy=(0.6, 0.4))))
    response = ResponseConfig(noise=0.0)
    sampler = TactileSampler(sim, response)
    link = PtyTactileLink(2, 9, link=str(tmp_path / 'pads'))
    link.open()
    received = []
    with Executor(realtime=True) as ex:
        ex.spawn(DriverNode, 'driver', parameters={'port': link.path, 'baseline_samples': 10,
                                                   'counts_to_microtesla': 1.0 / response.counts_per_microtesla})
        probe = ex.create_context('probe')
        probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels/raw',
                                  lambda m: received.append(taxels_to_numpy(m)), SENSOR_DATA)
        state = {'frames': 0}

        def tick() -> None:
            if state['frames'] == 20:  # after the baseline: press
                pad = sim.pad_pose('left')
                cube = pad.copy()
                cube[:3, 3] = pad[:3, 3] + pad[:3, 2] * 0.0032
                sim.set_object_pose(cube)
                sim.data.xfrc_applied[sim.object_body, :3] = -pad[:3, 2] * 3.0 + [0, 0, 0.005 * 9.81]
            sim.step(10)  # 20 ms of physics per 20 ms frame
            link.send(sampler.sample())
            state['frames'] += 1

        probe.create_timer(0.02, tick)
        assert ex.spin_until(lambda: len(received) >= 40, timeout_s=15.0), f'{len(received)} samples'
    link.close()
    assert list(received[0].pads) == ['left', 'right'] and not received[0].normalized
    first, last = received[0].readings, received[-1].readings
    np.testing.assert_allclose(first, 0.0, atol=1e-9)  # baseline-subtracted, nothing touching yet
    expected = sampler.response.deflection(sampler.extractor.readings())
    np.testing.assert_allclose(last, expected, atol=1.5)  # counts are integers: +-1 count rounding
    assert int(np.argmax(last[0, :, 2])) == 4 and last[0, 4, 2] > 300.0
    assert np.abs(last[1]).max() < 1.5


def test_taxel_stamps_stay_on_the_camera_clock_when_the_sim_drops_backlog(tmp_path) -> None:
    """A 0.6 s stall of the executor: the sim drops the physics backlog, and the driver's stamps keep up.

    The pads' vt1 device clock is the node clock since start, so after the stall the driver's
    clock-offset estimate still maps each frame onto the camera stamps' clock (with the sim time
    as device clock it lags by the dropped time for the estimator's whole window, seconds).
    """
    link = str(tmp_path / 'pads')
    taxels: list[int] = []
    images: list[int] = []
    with Executor(realtime=True) as ex:
        sim = ex.spawn(SimNode, 'sim', parameters={'tactile_link': link, 'cameras': ['wrist']})
        ex.spawn(DriverNode, 'driver', parameters={'port': link, 'baseline_samples': 5, 'counts_to_microtesla': 1.0})
        probe = ex.create_context('probe')
        probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels/raw',
                                  lambda m: taxels.append(stamp_to_ns(m.header.stamp)), SENSOR_DATA)
        probe.create_subscription('sensor_msgs/msg/Image', '/camera/wrist/color/image_raw',
                                  lambda m: images.append(stamp_to_ns(m.header.stamp)), SENSOR_DATA)
        assert ex.spin_until(lambda: len(taxels) >= 50, timeout_s=30.0), f'{len(taxels)} taxel frames'
        stall = probe.create_timer(0.01, lambda: (stall.cancel(), time.sleep(0.6)))
        assert ex.spin_until(lambda: sim.dropped_s > 0.3, timeout_s=10.0), f'dropped {sim.dropped_s} s'
        after = len(images)
        assert ex.spin_until(lambda: len(images) >= after + 20, timeout_s=30.0)
    stamps = np.array(taxels)
    # only images with taxel frames on both sides: the frames after the last images may still be on
    # their way through the pty when the run stops (CI once saw the last image 17 ms from the frame before it)
    bracketed = [image for image in images[after:] if image <= stamps.max()]
    assert len(bracketed) >= 15, f'{len(bracketed)} of {len(images) - after} images have a later taxel frame'
    offsets = [int(np.min(np.abs(stamps - image))) for image in bracketed]
    # 50 Hz frames: every image has a frame within 10 ms of it, plus the estimator's jitter
    assert max(offsets) < 15_000_000, f'nearest taxel frame per image after the stall, ms: {np.array(offsets) / 1e6}'
