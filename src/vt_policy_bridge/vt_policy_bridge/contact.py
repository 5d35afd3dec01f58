"""The Proprio baseline's aggregated 12-D contact wrench, from one normalized TaxelArray.

Per pad (message order, two pads): the force is the sum of the taxel readings and the torque
the sum of ``p_i x f_i`` about the pad centre, with ``p_i`` the taxel position of DESIGN.md's
grid contract (metres, pad frame) and ``f_i`` the reading (normalized units, pad frame):
``[Fx, Fy, Fz, Tx, Ty, Tz]`` of pad 0, then of pad 1. Units are those of the readings
(force) and readings x metres (torque): the policy sees the same scale it was trained on.
"""

from __future__ import annotations

import numpy as np

from vt_msgs_py.errors import ConversionError

WRENCH_SIZE = 12


def grid_positions(rows: int, cols: int, pitch_m: float) -> np.ndarray:
    """(rows*cols, 3) taxel positions, index i = r*cols + c at ((c-(cols-1)/2)p, (r-(rows-1)/2)p, 0)."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    return np.stack([(c - (cols - 1) / 2) * pitch_m, (r - (rows - 1) / 2) * pitch_m, np.zeros(rows * cols)], axis=1)


def contact_wrench(readings: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """12-D wrench from (2, N, 3) readings and (N, 3) taxel positions.

    :raises ConversionError: when the frame does not carry exactly two pads of N taxels.
    """
    readings = np.asarray(readings, dtype=np.float64)
    if readings.ndim != 3 or readings.shape[0] != 2 or readings.shape[1:] != positions.shape:
        raise ConversionError(f'contact wrench: readings {readings.shape} do not match 2 pads of '
                              f'{positions.shape[0]} taxels')
    force = readings.sum(axis=1)
    torque = np.cross(positions[None, :, :], readings).sum(axis=1)
    return np.concatenate([force, torque], axis=1).reshape(WRENCH_SIZE)
