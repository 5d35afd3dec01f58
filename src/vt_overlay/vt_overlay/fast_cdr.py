"""The replay's high-rate messages read straight from their CDR bytes: JointState and TaxelArray.

Replay reads every JointState (arm and gripper, 100 Hz each with ``report_type:=dev``) and one
TaxelArray per camera frame. rosbags' generic deserializer builds a dataclass per nested message:
about 16 us for a JointState and 130 us for a TaxelArray of 2 x 9 WrenchStamped, more than the
overlay itself costs per frame. These readers walk the little-endian CDR layout with
:class:`~vt_overlay.cdr_reader.CdrReader` (the raw Image reader uses it too) and hand the
values to the same checks as a decoded message gets (:func:`vt_msgs_py.convert.checked_taxel_frame`,
:meth:`~vt_overlay.joint_tracker.JointTracker.update`), so every check on the values stays in
one place. Both keep the layouts they meet (a recording's publishers send the same names and
frames every time; :class:`~vt_overlay.cdr_reader.HeaderCache`): after a publisher's first
message a JointState skips its names, and a TaxelArray skips its header, has its taxels' frame ids checked in one ``struct`` call and its
forces gathered from a float64 view of the bytes. :func:`header_stamp_ns` reads only a
message's header stamp (a taxel sample that is never the nearest one to a frame is never
decoded). A payload that is not CDR little-endian (big-endian, or an encapsulation the
deserializer refuses) returns ``None`` (the caller decodes it the slow way); truncated or
inconsistent bytes raise :class:`~vt_msgs_py.errors.ConversionError` with the byte offset.
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple

import numpy as np

from vt_msgs_py.convert import TaxelFrame, checked_taxel_frame, stamp_to_ns, taxels_to_numpy
from vt_msgs_py.errors import ConversionError
from vt_overlay.cdr_reader import MAX_PADDING, MAX_STRING, CdrReader, HeaderCache

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_STAMP_BE = struct.Struct('>iI')
#: layouts kept per message type (a recording has one or two publishers of each)
_MAX_LAYOUTS = 16
#: JointState names by the bytes from the frame id's length to the last name (a publisher sends the
#: same ones every time; length-prefixed, so they fix where the positions start)
_JOINT_NAMES: HeaderCache[tuple[str, ...]] = HeaderCache(_MAX_LAYOUTS)


def header_stamp_ns(data: bytes | bytearray | memoryview, what: str) -> int:
    """``header.stamp`` (ns) of a CDR message whose first field is a Header, in either byte order.

    Replay needs only the stamp of most messages it holds (every camera frame until it is drawn,
    every taxel sample that is never the nearest one): bytes 4-12, without decoding the rest.

    :param what: the message type, named in the error.
    :raises ConversionError: fewer than 12 bytes.
    """
    if len(data) < 12:
        raise ConversionError(f'{what} CDR: truncated: {len(data)} bytes, the header stamp ends at byte 12')
    sec, nsec = _STAMP.unpack_from(data, 4) if data[1] == 1 else _STAMP_BE.unpack_from(data, 4)
    if nsec >= 1_000_000_000:
        raise ConversionError(f'{what} CDR: header.stamp.nanosec {nsec} is outside [0, 999999999] at byte 8')
    return sec * 1_000_000_000 + nsec


class JointPositions(NamedTuple):
    """What the overlay takes from a JointState: names, positions (radians / metres), header stamp."""

    names: list[str]
    positions: np.ndarray
    stamp_ns: int


def joint_positions(data: bytes | bytearray | memoryview) -> JointPositions | None:
    """Names, positions and stamp of a CDR ``sensor_msgs/JointState`` (None: not CDR little-endian, decode it instead).

    :raises ConversionError: truncated or inconsistent bytes, naming the byte offset.
    """
    if len(data) < 4 or data[0] != 0 or data[1] != 1:  # CDR little-endian only; the deserializer takes the rest
        return None
    r = CdrReader(data, 'JointState')
    stamp = r.stamp()
    known = _JOINT_NAMES.find(data)
    if known is not None:
        names, r.off = known
        return JointPositions(list(names), _positions_to_end(r), stamp)
    r.string()  # header.frame_id
    names = r.strings()
    _JOINT_NAMES.keep(data, r.off, tuple(names))
    return JointPositions(names, _positions_to_end(r), stamp)


def _positions_to_end(r: CdrReader) -> np.ndarray:
    """A JointState's positions, after checking that its velocities and efforts fit and end it."""
    positions = r.doubles()
    r.skip_doubles()  # velocity
    r.skip_doubles()  # effort
    r.end()
    return positions


class _Stamp(NamedTuple):
    sec: int
    nanosec: int


class _Header(NamedTuple):
    stamp: _Stamp
    frame_id: str


class _Vector(NamedTuple):
    x: float
    y: float
    z: float


class _Wrench(NamedTuple):
    force: _Vector


class _Taxel(NamedTuple):
    header: _Header
    wrench: _Wrench


class _TaxelArray(NamedTuple):
    """The attributes :func:`taxels_to_numpy` reads, as a decoded TaxelArray has them."""

    header: _Header
    pads: list[str]
    taxels_per_pad: int
    normalized: bool
    taxels: list[Any]


_NO_STAMP = _Stamp(0, 0)
_THREE_DOUBLES = struct.Struct('<3d')


def taxel_frame(data: bytes | bytearray | memoryview) -> TaxelFrame | None:
    """A CDR ``vt_msgs/TaxelArray`` as a TaxelFrame (None: not CDR little-endian, decode it instead).

    :raises ConversionError: truncated or inconsistent bytes (naming the byte offset), or any
        problem :func:`taxels_to_numpy` finds in the values.
    """
    if len(data) < 4 or data[0] != 0 or data[1] != 1:  # CDR little-endian only; the deserializer takes the rest
        return None
    r = CdrReader(data, 'TaxelArray')
    stamp = r.stamp()
    frame_id, pads, n, normalized, count = _taxel_header(r, data)
    if n and pads and count == len(pads) * n:
        runs = _taxel_runs(data, r.off, len(pads), n)
        if runs is not None:
            readings, frame_ids = runs
            return checked_taxel_frame(stamp, pads, readings, normalized, frame_ids)
    return _taxels_one_by_one(data, r.off, count, stamp, frame_id, list(pads), n, normalized)


class _TaxelHeader(NamedTuple):
    """A TaxelArray's fields between its stamp and its taxels."""

    frame_id: str
    pads: tuple[str, ...]
    taxels_per_pad: int
    normalized: bool
    count: int  # taxels in the sequence


#: TaxelArray headers by the bytes from the frame id's length to the taxel count (a driver sends
#: the same ones every time)
_TAXEL_HEADERS: HeaderCache[_TaxelHeader] = HeaderCache(_MAX_LAYOUTS)


def _taxel_header(r: CdrReader, data: bytes | bytearray | memoryview) -> _TaxelHeader:
    """The fields after the stamp, ``r`` left at the first taxel; a header met before is not parsed again."""
    known = _TAXEL_HEADERS.find(data)
    if known is not None:
        header, r.off = known
        return header
    frame_id = r.string()
    pads = r.strings()
    n = r.u32()
    normalized = bool(r.u8())
    count = r.u32()
    if count > len(data):
        raise r.fail(f'bad sequence length {count}')
    header = _TaxelHeader(frame_id, tuple(pads), n, normalized, count)
    _TAXEL_HEADERS.keep(data, r.off, header)
    return header


class _TaxelLayout(NamedTuple):
    """Where the values of a taxel sequence lie (see :func:`_taxel_runs`).

    A message is laid out alike when ``check`` reads ``expected`` back from it; its forces are
    then gathered at ``forces`` from the message seen as float64s from byte 4 (CDR aligns
    doubles to 8 from there).
    """

    check: struct.Struct  # per taxel: frame-id length and frame id (with its NUL); the values skipped
    expected: tuple[int | bytes, ...]
    forces: np.ndarray  # (taxels * 3,) float64 indices of force x, y, z, taxel after taxel
    frame_ids: tuple[str, ...] | None  # per pad; None when a pad's taxels name different frames


#: layouts by (first taxel's offset, message size, pads, taxels per pad), the few a recording has
#: (one, usually): the split into pads is in the key because each layout keeps its pads' frames
_LAYOUTS: dict[tuple[int, int, int, int], _TaxelLayout] = {}


def _layout(data: bytes | bytearray | memoryview, off: int, pads: int, n: int) -> _TaxelLayout | None:
    """The layout of ``pads * n`` WrenchStamped from ``off`` to the end of ``data`` (None: they do not fit it)."""
    size = len(data)
    fmt, expected, forces, names, cursor, end = ['<'], [], [], [], off, off
    for _ in range(pads * n):
        if off + 12 > size:
            return None
        length = _U32.unpack_from(data, off + 8)[0]
        if length == 0 or length > MAX_STRING or off + 12 + length > size or data[off + 11 + length] != 0:
            return None
        force = 4 + ((off + 12 + length - 4 + 7) & ~7)
        fmt.append(f'{off + 8 - cursor}xI{length}s')  # the name with its NUL
        name = bytes(data[off + 12 : off + 12 + length])
        expected += [length, name]
        names.append(name)
        forces += [(force - 4) // 8 + k for k in range(3)]
        cursor, end = off + 12 + length, force + 48  # the stamp, force and torque (zero by contract) are not checked
        off = 4 + ((end - 4 + 3) & ~3)
    if not 0 <= size - end <= MAX_PADDING:
        return None
    return _TaxelLayout(struct.Struct(''.join(fmt)), tuple(expected), np.array(forces, dtype=np.intp),
                        _pad_frames(names, pads, n))


def _pad_frames(names: list[bytes], pads: int, n: int) -> tuple[str, ...] | None:
    """Each pad's frame from its taxels' frame ids (with their NUL); None when a pad's taxels name
    different frames or a name is not UTF-8 (the taxel-by-taxel reader then says which)."""
    frames = []
    for p in range(pads):
        own = names[p * n : (p + 1) * n]
        if own.count(own[0]) != n:
            return None
        try:
            frames.append(own[0][:-1].decode())
        except UnicodeDecodeError:
            return None
    return tuple(frames)


def _taxel_runs(data: bytes | bytearray | memoryview, off: int, pads: int, n: int) -> tuple[np.ndarray, tuple[str, ...]] | None:
    """(pads, n, 3) forces and the pads' frames of a well-formed taxel sequence, in two calls.

    The taxels of one recording are laid out alike from message to message (same frames, so
    same lengths and alignment): their layout is worked out once and kept (by where the
    sequence starts, the message size, the pad count and the taxels per pad, since the layout
    keeps each pad's frame). A layout is used only when the
    message has its frame-id lengths and frame ids, read back with one ``struct`` call, so a
    message laid out otherwise gets its own; the forces are then one gather from a float64 view
    of the bytes (no Python float per value). ``None`` when the sequence does not fit the message
    or a pad's taxels name different frames: the taxel-by-taxel reader then names the problem.
    """
    key = (off, len(data), pads, n)
    layout = _LAYOUTS.get(key)
    if layout is not None and layout.check.unpack_from(data, off) != layout.expected:
        layout = None
    if layout is None:
        layout = _layout(data, off, pads, n)
        if layout is None:
            return None
        if len(_LAYOUTS) >= _MAX_LAYOUTS:
            _LAYOUTS.clear()
        _LAYOUTS[key] = layout
    if layout.frame_ids is None:
        return None
    values = np.frombuffer(data, '<f8', (len(data) - 4) // 8, 4)
    return values[layout.forces].reshape(pads, n, 3).astype(np.float64, copy=False), layout.frame_ids


def _taxels_one_by_one(data: bytes | bytearray | memoryview, off: int, count: int, stamp: int, frame_id: str,
                       pads: list[str], n: int, normalized: bool) -> TaxelFrame:
    """The taxel sequence WrenchStamped by WrenchStamped, into :func:`taxels_to_numpy` (which names what is wrong)."""
    taxels = []
    headers: dict[bytes, _Header] = {}
    size = len(data)
    end = off
    try:
        for _ in range(count):  # WrenchStamped: stamp (skipped: the message's is used), frame_id, 6 doubles
            length = _U32.unpack_from(data, off + 8)[0]
            if length == 0 or length > MAX_STRING:
                raise ConversionError(f'TaxelArray CDR: bad frame_id length {length} at byte {off + 8} of {size}')
            start = off + 12
            if data[start + length - 1] != 0:
                raise ConversionError(f'TaxelArray CDR: frame_id of length {length} does not end in NUL at byte {start} of {size}')
            key = bytes(data[start : start + length - 1])
            header = headers.get(key)
            if header is None:
                header = headers[key] = _Header(_NO_STAMP, key.decode())
            off = 4 + ((start + length - 4 + 7) & ~7)
            fx, fy, fz = _THREE_DOUBLES.unpack_from(data, off)
            end = off + 48  # force, then the torque (zero by contract, not read)
            off = 4 + ((end - 4 + 3) & ~3)
            taxels.append(_Taxel(header, _Wrench(_Vector(fx, fy, fz))))
    except (struct.error, UnicodeDecodeError, IndexError) as exc:
        raise ConversionError(f'TaxelArray CDR: truncated or corrupt WrenchStamped at byte {off} of {size}: {exc}') from None
    if not 0 <= size - end <= MAX_PADDING:  # 1-3 bytes of padding are taken, as rosbags takes them
        raise ConversionError(f'TaxelArray CDR: {size} bytes, but the taxels end at byte {end}')
    msg = _TaxelArray(_Header(_Stamp(stamp // 1_000_000_000, stamp % 1_000_000_000), frame_id), pads, n, normalized, taxels)
    return taxels_to_numpy(msg)


def recorded_taxels(msg: Any) -> TaxelFrame:
    """A recorded TaxelArray (a :class:`~vt_msgs_py.bag.BagMessage`) as a TaxelFrame, from its bytes when possible.

    :raises ConversionError: bad bytes or values.
    """
    frame = taxel_frame(msg.data) if msg.msgtype == 'vt_msgs/msg/TaxelArray' else None
    return frame if frame is not None else taxels_to_numpy(msg.decode())


def recorded_joints(msg: Any) -> JointPositions:
    """A recorded JointState (a :class:`~vt_msgs_py.bag.BagMessage`): names, positions, stamp.

    :raises ConversionError: bad bytes.
    """
    joints = joint_positions(msg.data) if msg.msgtype == 'sensor_msgs/msg/JointState' else None
    if joints is not None:
        return joints
    decoded = msg.decode()
    return JointPositions(list(decoded.name), np.asarray(decoded.position, dtype=np.float64), stamp_to_ns(decoded.header.stamp))
