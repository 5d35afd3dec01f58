"""``vt-mold VERB ...``: casting molds, PCB spacer and casting sheet for a magnetic tactile pad.

Example::

    vt-mold check config/pad/pad_3x3.yaml --rig config/rig/xarm7_d435.yaml
    vt-mold build config/pad/pad_3x3.yaml -o out/pad_3x3
    vt-mold sheet config/pad/pad_4x4.yaml -o out/pad_4x4_sheet.md
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from vt_msgs_py.errors import VtError
from vt_pad_mold.cli import build, check, sheet

VERBS = {'build': build, 'sheet': sheet, 'check': check}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='vt-mold', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-v', '--verbose', action='store_true', help='log at DEBUG level')
    sub = parser.add_subparsers(dest='verb', required=True, metavar='VERB')
    for name, module in VERBS.items():
        doc = module.__doc__ or ''
        p = sub.add_parser(name, help=doc.split('\n')[0], description=doc,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``vt-mold``; exit code 0 on success, 2 on any refused input or failed check."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format='%(levelname)s %(name)s: %(message)s')
    try:
        return int(VERBS[args.verb].run(args))
    except VtError as exc:
        logging.getLogger('vt.pad_mold').error('%s', exc)
        return 2


if __name__ == '__main__':
    sys.exit(main())
