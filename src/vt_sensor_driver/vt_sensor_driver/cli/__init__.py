"""``vt-sensor VERB ...``: the sensor driver's tools, one module per verb.

Verbs::

    vt-sensor record --port /dev/ttyUSB0 --protocol vt1 --pads 2 --taxels 9 --duration 10 -o out/taxels
    vt-sensor fake-device --protocol vt1 --rate 50 --link /tmp/vt_fake
    vt-sensor stats out/demo_* -o scale.yaml
    vt-sensor monitor /tmp/vt_fake --protocol vt1 --pads 2 --taxels 9

``vt-sensor VERB --help`` explains every flag of a verb.
"""

from __future__ import annotations

from vt_runtime.verb_cli import dispatch

#: verb -> module implementing it (each has ``main(argv) -> int``)
VERBS: dict[str, tuple[str, str]] = {
    'record': ('vt_sensor_driver.cli.record', 'run the driver for S seconds and write /vt/taxels/raw to a new bag'),
    'fake-device': ('vt_sensor_driver.cli.fake_device', 'stream a fake board over a pseudo-terminal, with faults'),
    'stats': ('vt_sensor_driver.cli.stats', 'per-channel max-abs over recordings -> scale.yaml'),
    'monitor': ('vt_sensor_driver.cli.monitor', 'live text view of a sensor link and its counters'),
}


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the verb's ``main``; exit status 2 for an unknown or missing verb."""
    return dispatch('vt-sensor', VERBS, argv)
