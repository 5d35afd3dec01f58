"""Build the molds: Mold 1, Molds 2 + 3, the spacer (STL), a preview PNG and the casting sheet.

Writes into DIR: mold_1.stl, mold_2.stl, mold_3.stl, spacer.stl (print pose, mm),
reference/{pad,first_pour,second_pour,magnets}.stl (stack frame, not printed), manifest.yaml,
casting_sheet.md and preview.png, and prints the casting sheet. Refuses, naming the
constraint, a layout that does not fit the outline or walls that are too thin; refuses to finish
if a written mesh is not closed or a pin in mold_1.stl is more than 0.01 mm off its position.

Example::

    vt-mold build config/pad/pad_3x3.yaml -o out/pad_3x3
    vt-mold build config/pad/pad_3x3.yaml --rig config/rig/xarm7_d435.yaml -o out/pad_3x3
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from vt_pad_mold.cli.common import add_pad_arguments, add_prices_argument
from vt_pad_mold.pipeline import build_pad
from vt_pad_mold.sheet import to_markdown

_LOG = logging.getLogger('vt.pad_mold.build')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_pad_arguments(parser)
    add_prices_argument(parser)
    parser.add_argument('-o', '--output', default=None, metavar='DIR',
                        help='output folder, created if needed (default: ./<pad file stem>_mold)')
    parser.add_argument('--no-preview', action='store_true', help='skip rendering preview.png')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    out = Path(args.output) if args.output else Path(f'{Path(args.pad).stem}_mold')
    result = build_pad(args.pad, out, rig=args.rig, prices=args.prices, preview=not args.no_preview,
                       progress=not args.no_progress)
    print(to_markdown(result.sheet))  # noqa: T201 - the casting sheet is this command's output
    for name, path in result.export.files.items():
        report = result.export.reports[name]
        _LOG.info('%-28s %6d triangles, %9.1f mm^3, closed manifold', path, report['triangles'], report['volume_mm3'])
    _LOG.info('%s, %s%s', result.sheet_path, out / 'manifest.yaml',
              f', {result.preview_path}' if result.preview_path else '')
    return 0
