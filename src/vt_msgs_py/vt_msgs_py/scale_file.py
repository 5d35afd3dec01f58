"""The per-channel scale file: max-abs of baseline-subtracted microtesla over demonstrations.

A format shared across packages, so its one reader and writer live here: ``vt-sensor stats``
(and ``vt-sim make-scale``) write it, the driver and vt_sim's direct taxels normalize with it
live, and the overlay's replay (and the dataset exporter through it) normalizes raw-only
recordings with it afterwards.

Format (YAML)::

    pads: [left, right]
    taxels_per_pad: 9
    scale:            # [P][N][3] positive floats, microtesla: pad-major, then taxel, then x, y, z
      - [[12.5, 10.1, 40.2], ...]
      - [...]

Other top-level keys (``units``, ``recordings``, ``samples``, comments) are allowed and
ignored, so a tool may leave provenance in the file. Every problem is one
:class:`~vt_msgs_py.errors.ConfigError` naming the file and the field.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml_mapping


def load_scale(path: str | os.PathLike[str], pads: Sequence[str] | None = None,
               taxels_per_pad: int | None = None) -> tuple[list[str], np.ndarray]:
    """Read a scale file, optionally checking it against the configured layout.

    :param path: the YAML file.
    :param pads: configured pad names; the result is reordered to this order (a file may list
        the pads in any order) and must hold every one of them.
    :param taxels_per_pad: configured N; must equal the file's.
    :return: ``(pad names, scale)`` with ``scale`` of shape ``(P, N, 3)``, microtesla.
    :raises ConfigError: naming file and field: unreadable file, missing key, wrong shape,
        non-positive or non-finite entries, or a layout that differs from the configured one.
    """
    source = str(path)
    data = load_yaml_mapping(path, 'pads, taxels_per_pad, scale')
    for key in ('pads', 'taxels_per_pad', 'scale'):
        if key not in data:
            raise ConfigError(source, key, 'missing')
    file_pads = data['pads']
    if not (isinstance(file_pads, list) and file_pads and all(isinstance(p, str) and p for p in file_pads)):
        raise ConfigError(source, 'pads', f'expected a list of pad names, got {file_pads!r}')
    if len(set(file_pads)) != len(file_pads):
        raise ConfigError(source, 'pads', f'pad names repeat: {file_pads}')
    taxels = data['taxels_per_pad']
    if not isinstance(taxels, int) or isinstance(taxels, bool) or taxels < 1:
        raise ConfigError(source, 'taxels_per_pad', f'expected a positive integer, got {taxels!r}')
    scale = _scale_array(source, data['scale'], len(file_pads), taxels)
    if taxels_per_pad is not None and taxels != taxels_per_pad:
        raise ConfigError(source, 'taxels_per_pad', f'{taxels} in the file, but the sensor has {taxels_per_pad}')
    if pads is None:
        return list(file_pads), scale
    missing = [p for p in pads if p not in file_pads]
    if missing:
        raise ConfigError(source, 'pads', f'{file_pads} does not include the configured pad(s) {missing}')
    order = [file_pads.index(p) for p in pads]
    return list(pads), scale[order]


def _scale_array(source: str, value: Any, pads: int, taxels: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != pads:
        raise ConfigError(source, 'scale', f'expected {pads} pad entries, got {_describe(value)}')
    for p, pad in enumerate(value):
        if not isinstance(pad, list) or len(pad) != taxels:
            raise ConfigError(source, f'scale[{p}]', f'expected {taxels} taxels, got {_describe(pad)}')
        for t, channel in enumerate(pad):
            if not isinstance(channel, list) or len(channel) != 3:
                raise ConfigError(source, f'scale[{p}][{t}]', f'expected [x, y, z], got {channel!r}')
            for a, entry in enumerate(channel):
                if isinstance(entry, bool) or not isinstance(entry, int | float):
                    raise ConfigError(source, f'scale[{p}][{t}][{a}]', f'{entry!r} is not a number')
                if not (math.isfinite(entry) and entry > 0):
                    raise ConfigError(source, f'scale[{p}][{t}][{a}]', f'{entry!r} is not a positive finite number')
    return np.array(value, dtype=np.float64)


def _describe(value: Any) -> str:
    return f'{len(value)} entries' if isinstance(value, list) else repr(value)


def write_scale(path: str | os.PathLike[str], pads: Sequence[str], scale: np.ndarray,
                extra: dict[str, Any] | None = None) -> None:
    """Write a scale file (atomically: a reader never sees half a file).

    :param path: destination YAML file.
    :param pads: pad names, in the order of ``scale``'s first axis.
    :param scale: ``(P, N, 3)`` positive finite microtesla.
    :param extra: provenance keys written after the three required ones (e.g. ``samples``).
    :raises ValueError: when ``scale`` does not match ``pads`` or has non-positive entries.
    """
    array = np.asarray(scale, dtype=np.float64)
    if array.ndim != 3 or array.shape[0] != len(pads) or array.shape[2] != 3:
        raise ValueError(f'scale must have shape ({len(pads)}, N, 3), got {array.shape}')
    if not (np.all(np.isfinite(array)) and np.all(array > 0)):
        raise ValueError('scale entries must be positive and finite')
    document: dict[str, Any] = {
        'pads': list(pads),
        'taxels_per_pad': int(array.shape[1]),
        # 6 significant digits: the file is read by people too, and scale is not that precise
        'scale': [[[float(f'{v:.6g}') for v in channel] for channel in pad] for pad in array],
    }
    document.update(extra or {})
    header = '# Per-channel scale (max-abs of baseline-subtracted microtesla), [pad][taxel][x, y, z].\n'
    body = yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=120)
    target = Path(path)
    temporary = target.with_name(target.name + '.tmp')
    temporary.write_text(header + body)
    os.replace(temporary, target)
