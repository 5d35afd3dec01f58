"""Print the casting sheet: elastomer per pour (base and activator), magnets, filament, bill of materials.

Builds the solids in memory (the volumes are the built ones; needs the 'cad' extra) but writes no
geometry. Prints Markdown; -o also writes it to a file.

Example::

    vt-mold sheet config/pad/pad_3x3.yaml
    vt-mold sheet config/pad/pad_4x4.yaml --prices config/pad/prices.yaml -o out/pad_4x4_sheet.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vt_pad_mold.cli.common import add_pad_arguments, add_prices_argument
from vt_pad_mold.config import load_pad
from vt_pad_mold.errors import OutputError
from vt_pad_mold.parts import build_parts
from vt_pad_mold.pipeline import sheet_for
from vt_pad_mold.sheet import to_markdown


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_pad_arguments(parser)
    add_prices_argument(parser)
    parser.add_argument('-o', '--output', default=None, metavar='SHEET.md', help='also write the sheet to this file')


def run(args: argparse.Namespace) -> int:
    spec = load_pad(args.pad, args.rig)
    text = to_markdown(sheet_for(spec, build_parts(spec), args.prices))
    print(text)  # noqa: T201 - the casting sheet is this command's output
    if args.output:
        try:
            Path(args.output).write_text(text)
        except OSError as exc:
            raise OutputError(f'{args.output}: cannot write the casting sheet: {exc.strerror}') from None
    return 0
