"""CRC-16/CCITT-FALSE, the checksum of the ``vt1`` framing (docs/serial-protocol.md).

Poly 0x1021, init 0xFFFF, no reflection, xorout 0: exactly what :func:`binascii.crc_hqx`
computes when seeded with 0xFFFF, in C, which is why the parser can check 50k frames/s per
core. Firmware authors: Espressif's ROM ``crc16_le`` is the *reflected* variant and gives a
different value; the unreflected one is ``~crc16_be(~0xFFFF, buf, len)``.
"""

from __future__ import annotations

import binascii

#: The catalogue check value: CRC over the ASCII bytes ``b'123456789'``.
CHECK_VALUE = 0x29B1

_INIT = 0xFFFF


def crc16_ccitt_false(data: bytes | bytearray | memoryview) -> int:
    """Return the CRC-16/CCITT-FALSE of ``data`` (an int in 0..0xFFFF).

    :param data: the covered bytes (for ``vt1``: version through the last reading).
    """
    return binascii.crc_hqx(data, _INIT)
