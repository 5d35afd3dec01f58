"""The vt1 checksum is CRC-16/CCITT-FALSE exactly as the firmware contract specifies."""

from vt_sensor_driver.crc import CHECK_VALUE, crc16_ccitt_false

SPEC_FRAME = bytes.fromhex('a5 5a 01 01 02 01 07 00 00 00 e8 03 00 00 64 00 38 ff 2c 01 ff ff 00 00 ff 7f c0 8e')


def test_check_value_over_123456789() -> None:
    assert CHECK_VALUE == 0x29B1
    assert crc16_ccitt_false(b'123456789') == 0x29B1


def test_spec_example_crc_is_sent_low_byte_first() -> None:
    covered = SPEC_FRAME[2:-2]  # version through the last reading
    crc = crc16_ccitt_false(covered)
    assert crc == 0x8EC0
    assert SPEC_FRAME[-2:] == bytes([crc & 0xFF, crc >> 8])


def test_reflected_variant_differs() -> None:
    """Espressif's ROM crc16_le is the reflected (KERMIT-like) CRC: it must not match ours."""

    def crc16_reflected(data: bytes) -> int:
        crc = 0xFFFF
        for byte in data:
            crc ^= byte
            for _ in range(8):
                crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
        return crc

    assert crc16_reflected(b'123456789') != crc16_ccitt_false(b'123456789')
