"""``vt-overlay``: post-hoc overlays (``replay``), rig checks (``check-rig``), lambda tuning (``tune-lambda``).

Each verb lives in its own module with ``add_arguments(parser)`` and ``run(args) -> int``; this
module only dispatches. Exit status: 0 success, 1 a bad input or config (the message names the
file and field), 2 bad arguments, 3 check-rig found taxels outside an image.

    vt-overlay replay data/sample --rig config/rig/xarm7_d435.yaml --variant multi_arrows -o /tmp/out
"""

from __future__ import annotations

import argparse
import logging
import sys

from vt_msgs_py.errors import VtError
from vt_overlay.cli import check_rig, replay, tune_lambda

VERBS = {'replay': replay, 'check-rig': check_rig, 'tune-lambda': tune_lambda}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='vt-overlay', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-v', '--verbose', action='store_true', help='log debug messages to stderr')
    verbs = parser.add_subparsers(dest='verb', required=True, metavar='VERB')
    for name, module in VERBS.items():
        sub = verbs.add_parser(name, help=module.SUMMARY, description=module.__doc__,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vt-overlay`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format='%(levelname)s %(name)s: %(message)s')
    try:
        return VERBS[args.verb].run(args)
    except VtError as exc:
        sys.stderr.write(f'vt-overlay {args.verb}: error: {exc}\n')
        return 1


if __name__ == '__main__':
    sys.exit(main())
