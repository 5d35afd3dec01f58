"""``vt-sensor VERB ...``: the sensor driver's tools, one module per verb.

Verbs::

    vt-sensor record --port /dev/ttyUSB0 --protocol vt1 --pads 2 --taxels 9 --duration 10 -o out/taxels
    vt-sensor fake-device --protocol vt1 --rate 50 --link /tmp/vt_fake
    vt-sensor stats out/demo_* -o scale.yaml
    vt-sensor monitor /tmp/vt_fake --protocol vt1 --pads 2 --taxels 9

``vt-sensor VERB --help`` explains every flag of a verb.
"""

from __future__ import annotations

import importlib
import sys

from vt_sensor_driver.cli._common import emit

#: verb -> module implementing it (each has ``main(argv) -> int``)
VERBS: dict[str, tuple[str, str]] = {
    'record': ('vt_sensor_driver.cli.record', 'run the driver for S seconds and write /vt/taxels/raw to a new bag'),
    'fake-device': ('vt_sensor_driver.cli.fake_device', 'stream a fake board over a pseudo-terminal, with faults'),
    'stats': ('vt_sensor_driver.cli.stats', 'per-channel max-abs over recordings -> scale.yaml'),
    'monitor': ('vt_sensor_driver.cli.monitor', 'live text view of a sensor link and its counters'),
}


def _usage() -> str:
    lines = ['usage: vt-sensor VERB [options]   (vt-sensor VERB --help for the options)', '', 'verbs:']
    lines += [f'  {verb:<12} {summary}' for verb, (_, summary) in VERBS.items()]
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the verb's ``main``; exit status 2 for an unknown or missing verb."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args or args[0] in ('-h', '--help'):
        emit(_usage(), sys.stdout if args else sys.stderr)
        return 0 if args else 2
    verb, rest = args[0], args[1:]
    if verb not in VERBS:
        emit(f'vt-sensor: unknown verb {verb!r}\n\n{_usage()}')
        return 2
    module = importlib.import_module(VERBS[verb][0])
    return int(module.main(rest))
