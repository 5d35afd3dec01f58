"""``vt-dataset VERB ...``: demonstrations in, fine-tuning datasets out.

Example::

    vt-dataset accept demos/episode_* --rig config/rig/xarm7_d435.yaml
    vt-dataset export demos/episode_* --rig config/rig/xarm7_d435.yaml --variant none,avg_arrow -o datasets
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from vt_dataset.cli import accept, characterize, export, record, stats, validate
from vt_msgs_py.errors import VtError

VERBS = {'record': record, 'export': export, 'accept': accept, 'stats': stats,
         'characterize': characterize, 'validate': validate}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='vt-dataset', description=__doc__.split('\n\n')[0],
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
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format='%(levelname)s %(name)s: %(message)s')
    try:
        return int(VERBS[args.verb].run(args))
    except VtError as exc:
        logging.getLogger('vt.dataset').error('%s', exc)
        return 2


if __name__ == '__main__':
    sys.exit(main())
