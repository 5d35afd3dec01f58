"""``vt-sim make-scale``: the per-channel scale of the simulated pads, from scripted grasps.

As the paper normalizes real pads (max-abs of baseline-subtracted microtesla per channel over the
demonstrations), but over scripted sim grasps of the object at a few positions. A channel that
barely moves in those grasps (shear across the fingers) would otherwise get a scale of a few
noise sigmas and turn noise into full-scale arrows, so each channel's scale is floored at
``--floor`` times the largest scale of its pad.

Example::

    vt-sim make-scale -o src/vt_sim/vt_sim/data/sim_scale.yaml --episodes 3
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vt_msgs_py.errors import VtError
from vt_msgs_py.scale_file import write_scale
from vt_sim.cli import emit
from vt_sim.response import ResponseConfig
from vt_sim.scene import build_scene
from vt_sim.scripted import run_grasp_and_lift
from vt_sim.tactile_stream import TactileSampler


class _PeakTracker:
    """Samples the pads every ``every`` physics steps (50 Hz at 500 Hz physics) and keeps max-abs."""

    def __init__(self, sampler: TactileSampler, every: int = 10) -> None:
        self.sampler, self.every = sampler, every
        self.factor = 1.0 / sampler.response.config.counts_per_microtesla
        self.baseline = sampler.sample().counts * self.factor
        self.peak = np.zeros_like(self.baseline)
        self.steps = 0

    def __call__(self, _sim: object, _phase: str) -> None:
        self.steps += 1
        if self.steps % self.every == 0:
            value = np.abs(self.sampler.sample().counts * self.factor - self.baseline)
            np.maximum(self.peak, value, out=self.peak)


def measure_scale(episodes: int, floor: float, rig: str = '', seed: int = 0) -> np.ndarray:
    """``(P, N, 3)`` max-abs baseline-subtracted microtesla over ``episodes`` scripted grasps, floored."""
    rng = np.random.default_rng(seed)
    peak: np.ndarray | None = None
    for episode in tqdm(range(episodes), desc='scripted grasps', unit='episode', disable=None):
        offset = rng.uniform(-0.02, 0.02, 2) if episode else np.zeros(2)
        sim, _ = build_scene(rig, object_xy=(0.42 + offset[0], offset[1]), start_tool_xyz=(0.42, 0.0, 0.128))
        tracker = _PeakTracker(TactileSampler(sim, ResponseConfig(seed=seed + episode)))
        run_grasp_and_lift(sim, on_step=tracker)
        peak = tracker.peak if peak is None else np.maximum(peak, tracker.peak)
    if peak is None:
        raise ValueError('episodes must be >= 1')
    pad_max = peak.reshape(peak.shape[0], -1).max(axis=1)
    return np.maximum(peak, floor * pad_max[:, None, None])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='vt-sim make-scale', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', required=True, type=Path, help='scale YAML to write (vt_sensor_driver format)')
    parser.add_argument('--rig', default='', help="rig file (default: the checkout's config/rig/sim_xarm7.yaml)")
    parser.add_argument('--episodes', type=int, default=3, help='scripted grasps, the object moved up to 2 cm each')
    parser.add_argument('--floor', type=float, default=0.25,
                        help="each channel's scale is at least this fraction of its pad's largest (default 0.25)")
    args = parser.parse_args(argv)
    if args.episodes < 1 or not 0.0 <= args.floor <= 1.0:
        emit('vt-sim make-scale: --episodes must be >= 1 and --floor in [0, 1]', sys.stderr)
        return 2
    try:
        sim, _ = build_scene(args.rig)
        scale = measure_scale(args.episodes, args.floor, args.rig)
    except VtError as error:
        emit(f'vt-sim make-scale: {error}', sys.stderr)
        return 1
    write_scale(args.output, list(sim.pad_names), scale,
                extra={'units': 'microtesla', 'source': f'vt-sim make-scale --episodes {args.episodes} '
                       f'--floor {args.floor}', 'floor': args.floor})
    emit(f'wrote {args.output}: scale per axis (max over taxels) x {scale[..., 0].max():.0f}, '
         f'y {scale[..., 1].max():.0f}, z {scale[..., 2].max():.0f} uT')
    return 0
