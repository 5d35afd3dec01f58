"""Export recordings as one fine-tuning dataset per overlay variant (LeRobot v2.1 or npz).

For each variant, ``-o DIR/<variant>/`` gets every accepted episode (Appendix F.2; ``--include-rejected``
keeps the others) after its leading idle frames: frames at the schema's control rate (timestamp =
frame_index / fps); each camera frame drawn exactly as ``vt-overlay replay`` draws it (same
``--scale`` / rig ``scale_file`` normalization and ``--baseline-samples``) at native resolution, then
through the bridge's own preprocessing (openpi's resize_with_pad); the state as the schema composes
it (``visible_touch_xarm``: EE pose and grasp; ``visible_touch_xarm_proprio``: + the 12-D contact
wrench; ``droid``: joint and gripper positions); actions from consecutive steps (``ee_delta``:
world-frame Δxyz, Δaxis-angle with R_{t+1} = ΔR·R_t, grasp ±1; ``joint_velocity``: normalized joint
velocities and the gripper position); a ``/vt/tac_view`` slot gets the Tac-View image; the episode's
task is its prompt. ``lerobot``: parquet + one MP4 per camera + meta/*.jsonl + info.json, the layout
openpi's pinned LeRobot loads; ``npz``: one archive per episode (lossless images).

Example::

    vt-dataset export demos/episode_* --rig config/rig/xarm7_d435.yaml --variant none,avg_arrow,multi_arrows \\
        --schema visible_touch_xarm --format lerobot --scale demos/scale.yaml -o datasets
    vt-dataset export data/sample --rig config/rig/xarm7_d435.yaml --scale data/sample/scale.yaml \\
        --schema droid --variant none --task "pick up the red cube" -o /tmp/droid
"""

from __future__ import annotations

import argparse
import logging

from vt_dataset.cli.common import add_recording_arguments, expand, options_from
from vt_dataset.export import FORMATS, export
from vt_dataset.lerobot.video import CODECS, VideoOptions

_LOG = logging.getLogger('vt.dataset.export')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument('--variant', required=True,
                        help='comma-separated overlay variants, one dataset each (none = plain images)')
    parser.add_argument('--format', default='lerobot', choices=FORMATS, help='dataset format (default lerobot)')
    parser.add_argument('-o', '--output', required=True, help='output folder; each variant goes to OUTPUT/<variant>')
    parser.add_argument('--include-rejected', action='store_true', help='also export episodes that fail acceptance')
    parser.add_argument('--skip-damaged', action='store_true',
                        help='leave out recordings that have corrupt chunks (named in the log; exit 0) instead of '
                             'exporting what is left of them (exit 1)')
    parser.add_argument('--overwrite', action='store_true', help='replace existing non-empty variant folders')
    parser.add_argument('--jobs', type=int, default=None, help='worker processes (default: every core)')
    parser.add_argument('--codec', default='libx264', choices=sorted(CODECS), help='MP4 video codec (libx264)')
    parser.add_argument('--crf', type=int, default=30, help='encoder quality, lower is better (LeRobot: 30)')
    parser.add_argument('--gop', type=int, default=2, help='key frame interval in frames (LeRobot: 2)')
    parser.add_argument('--robot-type', default='xarm7', help='robot_type in info.json')
    parser.add_argument('--no-progress', action='store_true', help='no progress bars')


def run(args: argparse.Namespace) -> int:
    variants = tuple(v.strip() for v in args.variant.split(',') if v.strip())
    options = options_from(args, variants=variants, fmt=args.format, include_rejected=args.include_rejected,
                           skip_damaged=args.skip_damaged,
                           video=VideoOptions(args.codec, 'yuv420p', args.gop, args.crf), robot_type=args.robot_type)
    summary = export(expand(args.bags), options, args.output, args.jobs, args.overwrite, not args.no_progress)
    for source, reasons in summary.rejected:
        _LOG.info('rejected %s: %s', source, '; '.join(reasons))
    for failure in summary.failed:
        _LOG.error('skipped %s', failure)
    for line in summary.damaged:
        _LOG.error('%s', line)
    for line in summary.left_out:
        _LOG.warning('left out (--skip-damaged) %s', line)
    for reason, count in summary.report.undrawn.most_common():
        _LOG.warning('%d frame(s) without overlay: %s', count, reason)
    for reason, count in summary.report.failures.most_common(10):
        _LOG.warning('%d message(s) the overlay could not use: %s', count, reason)
    for variant, root in summary.roots.items():
        _LOG.info('%s: %d episode(s), %d task(s) -> %s', variant, len(summary.episodes), len(summary.tasks), root)
    return 0 if not summary.failed and not summary.damaged else 1
