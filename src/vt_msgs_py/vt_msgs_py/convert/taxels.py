"""``vt_msgs/TaxelArray`` <-> :class:`TaxelFrame` (readings as a (pads, N, 3) array).

The message carries one ``geometry_msgs/WrenchStamped`` per taxel, pad-major in taxel-index
order, each stamped with the message stamp and its pad's frame; ``wrench.force`` is the
taxel's 3-axis reading in the pad frame and torque is zero (DESIGN.md, **contract**). This is a
hot path (the driver publishes at 50 Hz and more, the overlay reads every message), so both
directions touch each taxel once in a tight loop and do all checks on the whole array.
Readings that are non-finite, or normalized readings outside [-1, 1], never get through:
they would end up as arrows in an image or as a policy input.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vt_msgs_py.convert.stamps import make_header, ns_to_stamp, stamp_to_ns
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class

# Slack on the normalized range, for float rounding in a device's or driver's scaling.
NORMALIZED_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class TaxelFrame:
    """One TaxelArray as arrays; ``readings`` is read-only."""

    # sample time of every taxel, integer ns
    stamp_ns: int
    # pad names in message order, e.g. ('left', 'right')
    pads: tuple[str, ...]
    # (len(pads), taxels_per_pad, 3) float64: force x, y, z of each taxel in its pad frame;
    # microtesla when not normalized, [-1, 1] when normalized
    readings: np.ndarray
    # True: readings scaled to [-1, 1]; False: baseline-subtracted microtesla
    normalized: bool
    # one TF frame per pad, e.g. ('left_pad', 'right_pad')
    frame_ids: tuple[str, ...]

    @property
    def taxels_per_pad(self) -> int:
        """N, the number of taxels on each pad."""
        return int(self.readings.shape[1])

    def pad(self, name: str) -> np.ndarray:
        """Readings of one pad, (N, 3).

        :raises ConversionError: for a pad this frame does not carry.
        """
        try:
            return self.readings[self.pads.index(name)]
        except ValueError:
            raise ConversionError(f'pad: {name!r} is not in this frame (pads {list(self.pads)})') from None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TaxelFrame):
            return NotImplemented
        return (
            self.stamp_ns == other.stamp_ns
            and self.pads == other.pads
            and self.normalized == other.normalized
            and self.frame_ids == other.frame_ids
            and np.array_equal(self.readings, other.readings)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable-looking array content: not hashable


def taxels_to_numpy(msg: Any) -> TaxelFrame:
    """Read a TaxelArray into a :class:`TaxelFrame`.

    Torques are ignored (the contract fixes them at zero).

    :param msg: a ``vt_msgs/TaxelArray`` (typestore dataclass or rclpy object).
    :raises ConversionError: when ``len(taxels) != len(pads) * taxels_per_pad``, pad names
        repeat, the taxels of one pad have different frame ids, a reading is non-finite, or a
        normalized reading is outside [-1, 1] (+ :data:`NORMALIZED_TOLERANCE`).
    """
    pads = tuple(msg.pads)
    n = int(msg.taxels_per_pad)
    taxels = msg.taxels
    if len(taxels) != len(pads) * n:
        raise ConversionError(
            f'TaxelArray.taxels: {len(taxels)} entries, expected len(pads) x taxels_per_pad'
            f' = {len(pads)} x {n} = {len(pads) * n} (pads {list(pads)})'
        )
    values: list[tuple[float, float, float]] = []
    frames: list[str] = []
    for taxel in taxels:
        force = taxel.wrench.force
        values.append((force.x, force.y, force.z))
        frames.append(taxel.header.frame_id)
    readings = np.array(values, dtype=np.float64).reshape(len(pads), n, 3)
    frame_ids = []
    for p, pad in enumerate(pads):
        own = frames[p * n : (p + 1) * n]
        if not own:
            frame_ids.append('')
            continue
        if own.count(own[0]) != n:
            raise ConversionError(
                f'TaxelArray.taxels[{p * n}:{(p + 1) * n}].header.frame_id: pad {pad!r} mixes frames {sorted(set(own))}'
            )
        frame_ids.append(own[0])
    return checked_taxel_frame(stamp_to_ns(msg.header.stamp), pads, readings, bool(msg.normalized), tuple(frame_ids))


def checked_taxel_frame(
    stamp_ns: int, pads: tuple[str, ...], readings: np.ndarray, normalized: bool, frame_ids: tuple[str, ...]
) -> TaxelFrame:
    """A TaxelFrame of a message's values, after the checks every reader of TaxelArrays applies.

    :func:`taxels_to_numpy` and readers straight from CDR bytes (replay's) build their frames
    here, so that no path lets through what another refuses.

    :param readings: (len(pads), N, 3) float64, owned by the frame from now on (made read-only).
    :raises ConversionError: pad names repeat or are empty, a reading is non-finite, or a
        normalized reading is outside [-1, 1] (+ :data:`NORMALIZED_TOLERANCE`).
    """
    _check_pads(pads, 'TaxelArray.pads')
    _check_readings(readings, pads, normalized, 'TaxelArray.taxels')
    readings.flags.writeable = False
    return TaxelFrame(stamp_ns, pads, readings, normalized, frame_ids)


def numpy_to_taxels(
    readings: Any,
    pads: Sequence[str],
    normalized: bool,
    stamp_ns: int,
    frame_ids: Sequence[str] | None = None,
) -> Any:
    """Build a ``vt_msgs/msg/TaxelArray`` from a (pads, N, 3) array.

    :param readings: (len(pads), N, 3) force x, y, z per taxel in its pad frame: microtesla
        (``normalized=False``) or [-1, 1] (``normalized=True``).
    :param pads: pad names, e.g. ``['left', 'right']``.
    :param normalized: which of the two scales ``readings`` is in (must be a bool).
    :param stamp_ns: sample time, integer ns; also stamps every taxel.
    :param frame_ids: one frame per pad; default ``f'{pad}_pad'``.
    :raises ConversionError: for a shape that does not match ``pads``, repeated or empty pad
        names, a wrong number of frame ids, non-finite readings, or normalized readings
        outside [-1, 1].
    """
    try:
        arr = np.asarray(readings, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConversionError(f'readings: not an array of numbers ({err})') from None
    pads = tuple(pads)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] != len(pads):
        raise ConversionError(
            f'readings: shape {arr.shape}, expected (len(pads), N, 3) = ({len(pads)}, N, 3)'
        )
    _check_pads(pads, 'pads')
    if not isinstance(normalized, bool | np.bool_):
        raise ConversionError(f'normalized: {normalized!r} is not a bool')
    normalized = bool(normalized)
    frames = tuple(f'{pad}_pad' for pad in pads) if frame_ids is None else tuple(frame_ids)
    if len(frames) != len(pads) or not all(isinstance(f, str) for f in frames):
        raise ConversionError(f'frame_ids: {list(frames)} is not one str per pad {list(pads)}')
    _check_readings(arr, pads, normalized, 'readings')
    time_cls = msg_class('builtin_interfaces/msg/Time')
    header_cls = msg_class('std_msgs/msg/Header')
    vector_cls = msg_class('geometry_msgs/msg/Vector3')
    wrench_cls = msg_class('geometry_msgs/msg/Wrench')
    stamped_cls = msg_class('geometry_msgs/msg/WrenchStamped')
    stamp = ns_to_stamp(stamp_ns)
    sec, nanosec = stamp.sec, stamp.nanosec
    taxels = []
    for frame, rows in zip(frames, arr.tolist(), strict=True):
        for x, y, z in rows:
            taxels.append(
                stamped_cls(
                    header_cls(time_cls(sec, nanosec), frame),
                    wrench_cls(vector_cls(x, y, z), vector_cls(0.0, 0.0, 0.0)),
                )
            )
    return msg_class('vt_msgs/msg/TaxelArray')(
        header=make_header(stamp_ns, ''),
        pads=list(pads),
        taxels_per_pad=int(arr.shape[1]),
        normalized=normalized,
        taxels=taxels,
    )


def _check_pads(pads: tuple[str, ...], field: str) -> None:
    """Pad names must be distinct non-empty strings: they key the rig file's pad table."""
    for pad in pads:
        if not isinstance(pad, str) or not pad:
            raise ConversionError(f'{field}: pad name {pad!r} is not a non-empty str')
    if len(set(pads)) != len(pads):
        dup = next(p for i, p in enumerate(pads) if p in pads[:i])
        raise ConversionError(f'{field}: pad {dup!r} appears more than once in {list(pads)}')


def _check_readings(readings: np.ndarray, pads: tuple[str, ...], normalized: bool, field: str) -> None:
    """Refuse non-finite readings and, when normalized, readings outside [-1, 1], naming the taxel."""
    if not readings.size:
        return
    # One reduction decides the common case: max |r| is NaN when any reading is NaN.
    peak = float(np.abs(readings).max())
    if (peak <= 1.0 + NORMALIZED_TOLERANCE) if normalized else (peak < np.inf):
        return
    finite = np.isfinite(readings)
    if not finite.all():
        p, i, axis = (int(v) for v in np.argwhere(~finite)[0])
        raise ConversionError(
            f'{field}: pad {pads[p]!r} taxel {i} force.{"xyz"[axis]} is {readings[p, i, axis]} (non-finite)'
        )
    if normalized:
        outside = np.abs(readings) > 1.0 + NORMALIZED_TOLERANCE
        if outside.any():
            p, i, axis = (int(v) for v in np.argwhere(outside)[0])
            raise ConversionError(
                f'{field}: pad {pads[p]!r} taxel {i} force.{"xyz"[axis]} is {readings[p, i, axis]},'
                f' outside [-1, 1] although normalized is true'
            )
