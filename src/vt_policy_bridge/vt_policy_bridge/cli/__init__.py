"""``vt-policy``: one module per verb (``serve-scripted``, ``eval-report``, ``run``).

Example::

    vt-policy serve-scripted --port 8000 --latency-ms 300
    vt-policy eval-report vt_episodes/ --baseline baseline
"""

from __future__ import annotations

import argparse
import logging
import sys
from importlib import import_module

VERBS = {
    'serve-scripted': 'vt_policy_bridge.cli.serve_scripted',
    'eval-report': 'vt_policy_bridge.cli.eval_report',
    'run': 'vt_policy_bridge.cli.run',
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='vt-policy', description='Visible Touch policy bridge tools.')
    parser.add_argument('-v', '--verbose', action='store_true', help='log at DEBUG level')
    sub = parser.add_subparsers(dest='verb', required=True, metavar='VERB')
    for verb, module_name in VERBS.items():
        module = import_module(module_name)
        doc = (module.__doc__ or '').strip().splitlines()[0]
        verb_parser = sub.add_parser(verb, help=doc, description=module.__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(verb_parser)
        verb_parser.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format='%(asctime)s %(levelname)s %(name)s: %(message)s')
    return int(args.run(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
