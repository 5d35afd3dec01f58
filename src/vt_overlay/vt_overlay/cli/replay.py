"""``vt-overlay replay``: render every camera frame of recordings for every variant, into new rosbag2 folders.

Every input topic is copied through unchanged and each rig camera's overlay topic is added
(``/camera/external/color/image_raw`` -> ``/camera/external/color/image_overlay``,
``<x>/image_raw/compressed`` -> ``<x>/image_overlay/compressed``), plus ``/vt/tac_view`` when the
rig sets ``overlay.tac_view``. With one input and one variant OUT is the output bag; otherwise
OUT holds ``<variant>/<input name>/``. Recordings with only ``/vt/taxels/raw`` are normalized
with ``--scale`` (or the rig's ``sensor.scale_file``).

Example (the sample recording, two variants, a preview sheet):

    vt-overlay replay data/sample --rig config/rig/xarm7_d435.yaml \\
        --variant multi_arrows,binbars -o /tmp/overlays --preview /tmp/overlays.png
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
from collections.abc import Callable
from pathlib import Path

from vt_msgs_py.errors import ConfigError
from vt_overlay.contact_sheet import contact_sheet, write_png
from vt_overlay.replay import ReplayJob, ReplayStats, output_folders
from vt_overlay.replay_runner import ReplayBatchError, run_replay
from vt_overlay.rig import VARIANTS, load_rig

_log = logging.getLogger(__name__)
SUMMARY = 'render overlays into copies of recordings (every variant, every camera)'


@dataclasses.dataclass(frozen=True)
class ReplayConfig:
    inputs: list[Path]
    rig: Path
    variants: list[str]
    output: Path
    scale: Path | None
    baseline_samples: int
    preview: Path | None
    jobs: int
    preview_frames: int = 4


def variant_list(text: str) -> list[str]:
    """``--variant``: comma-separated, each one of :data:`~vt_overlay.rig.VARIANTS`, none twice (argparse type)."""
    variants = [v.strip() for v in text.split(',') if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if not variants or bad:
        raise argparse.ArgumentTypeError(f'{", ".join(bad) or repr(text)}: not among {", ".join(VARIANTS)}')
    if len(set(variants)) != len(variants):
        raise argparse.ArgumentTypeError(f'{text!r} repeats a variant')
    return variants


def at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (argparse names the flag and exits 2 otherwise)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
        if value < low:
            raise argparse.ArgumentTypeError(f'{value} must be >= {low}')
        return value
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('inputs', nargs='+', type=Path, metavar='IN', help='rosbag2 folders or .mcap files to replay')
    parser.add_argument('--rig', type=Path, required=True, help='rig YAML: robot, pads, cameras (e.g. config/rig/xarm7_d435.yaml)')
    parser.add_argument('--variant', required=True, type=variant_list,
                        help=f'comma-separated variants to render, of: {", ".join(VARIANTS)}')
    parser.add_argument('-o', '--output', type=Path, required=True,
                        help='output bag (one input, one variant) or folder of <variant>/<input name>/ bags; must not exist')
    parser.add_argument('--scale', type=Path, help='scale file for normalizing /vt/taxels/raw (default: the rig\'s sensor.scale_file)')
    parser.add_argument('--baseline-samples', type=at_least(0), default=0, metavar='K',
                        help='subtract the mean of the first K raw samples of each input (recordings without a baseline); default 0')
    parser.add_argument('--preview', type=Path, metavar='PNG',
                        help='also write a contact sheet of sample frames per variant (the first input, its first '
                             'rig camera with frames)')
    parser.add_argument('--jobs', type=at_least(1), default=os.cpu_count() or 1, metavar='N',
                        help='worker processes across inputs (default: all cores)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def config_from(args: argparse.Namespace) -> ReplayConfig:
    variants = list(args.variant)  # checked by the parser (variant_list)
    if args.output.exists() and any(args.output.iterdir()):
        raise ConfigError(str(args.output), '-o', 'exists and is not empty')
    return ReplayConfig(list(args.inputs), args.rig, variants, args.output, args.scale, args.baseline_samples,
                        args.preview, args.jobs)


def _summarize(stats: list[ReplayStats]) -> None:
    for s in stats:
        reasons = '; '.join(f'{r} x{n}' for r, n in s.reasons.most_common(3))
        replaced = ', '.join(f'{t} x{n}' for t, n in s.replaced.items())
        sys.stdout.write(
            f'{s.input}: {s.messages} messages, {s.frames} frames rendered: {s.drawn} drawn, {s.markers_only} markers only,'
            f' {s.unchanged} unchanged, {s.failures} failures' + (f' ({reasons})' if reasons else '')
            + (f'; recorded overlays replaced, not copied: {replaced}' if replaced else '')
            + (f'; FAILED: {s.skipped_chunks} corrupt chunk(s) of the input skipped (see the warnings)'
               if s.skipped_chunks else '') + '\n'
        )


def run(args: argparse.Namespace) -> int:
    cfg = config_from(args)
    folders = output_folders(cfg.inputs, cfg.variants, cfg.output)
    jobs = [
        ReplayJob(path, folders[path], cfg.rig, cfg.scale, cfg.baseline_samples, cfg.preview_frames if k == 0 and cfg.preview else 0)
        for k, path in enumerate(cfg.inputs)
    ]
    try:
        stats = run_replay(jobs, cfg.jobs, show_progress=not args.no_progress)
    except ReplayBatchError as exc:
        _summarize(exc.stats)  # what finished, then the error (exit status 1)
        raise
    _summarize(stats)
    if cfg.preview is not None:
        first = stats[0]
        if any(first.previews.values()):
            write_png(cfg.preview, contact_sheet(first.previews, first.start_ns))
            sys.stdout.write(f'preview: {cfg.preview}\n')
        else:  # the bags are written: a missing sheet is no reason to fail them
            why = (f'no sample frame of camera {first.preview_camera!r} could be drawn' if first.preview_camera else
                   f'none of the rig cameras {[c.name for c in load_rig(cfg.rig).cameras]} has frames there')
            _log.warning('--preview: %s in %s: %s not written', why, first.input, cfg.preview)
    return 1 if any(s.skipped_chunks for s in stats) else 0  # the outputs lack what those chunks held
