"""``TOOL VERB [options]`` dispatch for the command-line tools that keep one module per verb.

Each verb module has ``main(argv) -> int`` and its own argparse with ``--help``; importing it
only when its verb is asked for keeps ``TOOL --help`` fast (no OpenCV, MuJoCo or Pinocchio load).
"""

from __future__ import annotations

import importlib
import sys

#: verb -> (module implementing it, one-line summary)
Verbs = dict[str, tuple[str, str]]


def usage(prog: str, verbs: Verbs) -> str:
    lines = [f'usage: {prog} VERB [options]   ({prog} VERB --help for the options)', '', 'verbs:']
    lines += [f'  {verb:<12} {summary}' for verb, (_, summary) in verbs.items()]
    return '\n'.join(lines)


def dispatch(prog: str, verbs: Verbs, argv: list[str] | None = None) -> int:
    """Run the verb's ``main``; usage on ``-h``/``--help`` (exit 0), exit 2 for a missing or unknown verb."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] in ('-h', '--help'):
        (sys.stdout if args else sys.stderr).write(usage(prog, verbs) + '\n')
        return 0 if args else 2
    verb, rest = args[0], args[1:]
    if verb not in verbs:
        sys.stderr.write(f'{prog}: unknown verb {verb!r}\n\n{usage(prog, verbs)}\n')
        return 2
    return int(importlib.import_module(verbs[verb][0]).main(rest))
