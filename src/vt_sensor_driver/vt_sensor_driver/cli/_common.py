"""Argument checks and logging setup shared by the ``vt-sensor`` verbs."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Callable
from typing import TextIO

from vt_sensor_driver.protocols import PROTOCOLS


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = _float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text!r} is not > 0')
    return value


def probability(text: str) -> float:
    """argparse type: a number in [0, 1]."""
    value = _float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f'{text!r} is not a probability in [0, 1]')
    return value


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'{text!r} is negative')
    return value


def int_in(low: int, high: int) -> Callable[[str], int]:
    """argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'{value} is outside {low}..{high}')
        return value

    parse.__name__ = f'integer {low}..{high}'
    return parse


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not finite')
    return value


def pad_names(parser: argparse.ArgumentParser, text: str | None, pads: int) -> list[str]:
    """``left,right`` -> names; default ``left,right`` for 2 pads, ``pad0..`` otherwise (exit 2 if bad)."""
    if text is None:
        return ['left', 'right'] if pads == 2 else [f'pad{i}' for i in range(pads)]
    names = [n.strip() for n in text.split(',')]
    if len(names) != pads or not all(names) or len(set(names)) != len(names):
        parser.error(f'--pad-names {text!r}: need {pads} distinct non-empty names separated by commas')
    return names


def add_layout_arguments(parser: argparse.ArgumentParser, required: bool) -> None:
    """--protocol, --pads, --taxels, --pad-names (required for record, defaulted elsewhere)."""
    parser.add_argument('--protocol', choices=PROTOCOLS, required=required, default=None if required else 'vt1',
                        help='framing of the stream (docs/serial-protocol.md)' + ('' if required else '; default vt1'))
    parser.add_argument('--pads', type=int_in(1, 4), required=required, default=None if required else 2,
                        help='pads on the link, 1..4' + ('' if required else '; default 2'))
    parser.add_argument('--taxels', type=int_in(1, 64), required=required, default=None if required else 9,
                        help='taxels per pad, 1..64' + ('' if required else '; default 9'))
    parser.add_argument('--pad-names', default=None, metavar='A,B',
                        help='pad names in link order, comma-separated; default left,right for 2 pads, else pad0,pad1,...')


def setup_logging(verbose: bool) -> None:
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        format='%(levelname)s %(name)s: %(message)s')


def emit(text: str, stream: TextIO | None = None) -> None:
    """Write one line of a command's output (the only place the verbs print).

    :param stream: ``sys.stdout`` for results other programs read (the fake's pty path), default
        ``sys.stderr`` for status lines.
    """
    out = stream or sys.stderr
    out.write(text + '\n')
    out.flush()
