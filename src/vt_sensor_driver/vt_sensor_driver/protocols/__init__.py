"""The three framings of docs/serial-protocol.md behind one :class:`~.base.Parser` interface."""

from __future__ import annotations

from collections.abc import Callable

from vt_sensor_driver.protocols.anyskin import AnySkinParser
from vt_sensor_driver.protocols.base import Parser, ParserStats, RawSample
from vt_sensor_driver.protocols.csv_text import CsvParser
from vt_sensor_driver.protocols.vt1 import Vt1Parser

#: The values of the ``protocol`` parameter.
PROTOCOLS = ('vt1', 'csv', 'anyskin')

__all__ = ['PROTOCOLS', 'AnySkinParser', 'CsvParser', 'Parser', 'ParserStats', 'RawSample', 'Vt1Parser', 'make_parser']


def make_parser(
    protocol: str,
    pads: int,
    taxels: int,
    anyskin_limit: float = 50000.0,
    log_callback: Callable[[str], None] | None = None,
) -> Parser:
    """Build the parser for ``protocol``.

    :param protocol: one of :data:`PROTOCOLS`.
    :param pads: configured pad count.
    :param taxels: configured taxels per pad.
    :param anyskin_limit: plausibility limit of ``anyskin`` values (the firmware's units).
    :param log_callback: receives ``csv`` device log lines.
    :raises ValueError: naming the value, for an unknown protocol or a layout outside the contract.
    """
    if protocol == 'vt1':
        return Vt1Parser(pads, taxels)
    if protocol == 'csv':
        return CsvParser(pads, taxels, log_callback=log_callback)
    if protocol == 'anyskin':
        return AnySkinParser(pads, taxels, limit=anyskin_limit)
    raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
