"""Cost of the simulated rig per frame on this machine: physics, contacts, rendering.

Prints median and p99 of: one physics step (500 Hz), one tactile sample (contacts -> counts),
one render of each rig camera with our settings (one reused ``mujoco.Renderer``, shadows,
reflections and skybox off) beside the naive baseline (MuJoCo's defaults: shadows on; and a new
Renderer per frame), the cost of turning each frame into its ``sensor_msgs/Image`` (what the
node publishes), and the real-time budget this leaves: the share of one core that 500 Hz
physics + 50 Hz tactile + 15 Hz of both cameras (render + message) take.

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/bench_sim_step_render.py``
"""

from __future__ import annotations

import os

os.environ.setdefault('MUJOCO_GL', 'egl')

import statistics
import sys
import time
from collections.abc import Callable

import mujoco
import numpy as np

from vt_msgs_py.convert import numpy_to_image
from vt_sim.render import CameraRenderer
from vt_sim.scene import build_scene
from vt_sim.scripted import DEFAULT_SEGMENTS, run_grasp_and_lift
from vt_sim.tactile_stream import TactileSampler


def measure(fn: Callable[[], object], repeats: int, warmup: int = 3) -> tuple[float, float]:
    """(median, p99) of ``fn`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times), float(np.percentile(times, 99))


def row(label: str, stats: tuple[float, float], note: str = '') -> None:
    sys.stdout.write(f'{label:<52} median {stats[0]:8.3f} ms   p99 {stats[1]:8.3f} ms  {note}\n')


def main() -> None:
    sim, _ = build_scene()
    run_grasp_and_lift(sim, DEFAULT_SEGMENTS[:4])  # measure while holding the box up: contacts active
    sampler = TactileSampler(sim)
    sys.stdout.write(f'state: {sim.data.ncon} contacts, object {sim.object_height() * 1000:.0f} mm up\n')
    step = measure(sim.step, 2000)
    row('physics step (2 ms of sim time)', step)
    tactile = measure(sampler.sample, 500)
    row('tactile sample (contacts -> kernel -> counts)', tactile)
    render_total = 0.0
    with CameraRenderer(sim) as cameras:
        for name in cameras.names:
            ours = measure(lambda n=name: cameras.render(n, copy=False), 100)
            intr = sim.rig.camera(name).intrinsics
            sim.model.vis.quality.shadowsize = 4096  # MuJoCo's default shadow map, with a shadow-casting light
            sim.model.light_castshadow[:] = 1
            naive_renderer = mujoco.Renderer(sim.model, intr.height, intr.width)

            def naive_shadows(n: str = name, r: mujoco.Renderer = naive_renderer) -> None:
                r.update_scene(sim.data, camera=n)
                r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 1
                r.render()

            def naive_new(n: str = name, h: int = intr.height, w: int = intr.width) -> None:
                with mujoco.Renderer(sim.model, h, w) as r:
                    r.update_scene(sim.data, camera=n)
                    r.render()

            shadows = measure(naive_shadows, 30)
            sim.model.vis.quality.shadowsize = 0
            sim.model.light_castshadow[:] = 0
            fresh = measure(naive_new, 10, warmup=1)
            naive_renderer.close()
            row(f'render {name} {intr.width}x{intr.height} (reused, no shadows)', ours)
            row('  naive: shadows on (4096 map)', shadows, f'x{shadows[0] / ours[0]:.1f}')
            row('  naive: new Renderer per frame', fresh, f'x{fresh[0] / ours[0]:.1f}')
            frame = cameras.render(name)
            message = measure(lambda f=frame: numpy_to_image(f.copy(), 'rgb8', 0, 'cam'), 100)
            row('  + copy into its sensor_msgs/Image', message)
            render_total += ours[0] + message[0]
    budget = (500 * step[0] + 50 * tactile[0] + 15 * render_total) / 1000
    sys.stdout.write(f'real-time load: {budget * 100:.0f} % of one core for 500 Hz physics, 50 Hz pads, '
                     f'15 Hz both cameras incl. messages (median costs)\n')


if __name__ == '__main__':
    main()
