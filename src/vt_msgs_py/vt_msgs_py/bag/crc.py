"""CRC-32 of MCAP chunk records (zlib's polynomial), at memory speed.

Every chunk's records are checksummed when written and checked when read. zlib's ``crc32``
runs at about 5 GB/s on the CPUs we measured; ISA-L's (carry-less multiply, the same values:
the test suite compares them) at about 60. A 640x480 overlay replay checksums each input frame's
chunk and the output chunk of frame and overlay: 0.55 ms of a 4 ms frame with zlib, 0.04 ms here.
"""

from __future__ import annotations

from isal.isal_zlib import crc32

__all__ = ['crc32']
