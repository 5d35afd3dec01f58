"""Typed reading of YAML mappings for the rig file: every error names the file, the dotted field and the value."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import ConfigError

_log = logging.getLogger('vt_overlay.rig')


class FieldReader:
    """Typed access to one YAML mapping, every error naming the file and the dotted field (``cameras[1].parent``)."""

    def __init__(self, source: str, data: Any, path: str) -> None:
        self.source, self.path = source, path
        if not isinstance(data, dict):
            raise ConfigError(source, path or '(top level)', f'expected a mapping, got {data!r}')
        self.data = data

    def warn_unknown(self, known: Iterable[str]) -> None:
        """Warn of every key outside this block's schema, naming file and field.

        A misspelt key (``lamda``, ``info_topc``) would otherwise be ignored and its default used
        without a word. A warning, not an error: files written for a later version still load.
        """
        names = tuple(known)
        for key in self.data:
            if key not in names:
                _log.warning('%s: %s: unknown key, ignored (known here: %s)', self.source, self.field(str(key)),
                             ', '.join(names))

    def field(self, key: str) -> str:
        return f'{self.path}.{key}' if self.path else key

    def fail(self, key: str, problem: str) -> ConfigError:
        return ConfigError(self.source, self.field(key), problem)

    def has(self, key: str) -> bool:
        return self.data.get(key) is not None

    def sub(self, key: str, required: bool = False) -> FieldReader:
        if key not in self.data or self.data[key] is None:
            if required:
                raise self.fail(key, 'missing')
            return FieldReader(self.source, {}, self.field(key))
        return FieldReader(self.source, self.data[key], self.field(key))

    def text(self, key: str, default: str | None = None) -> str:
        value = self.data.get(key, default)
        if value is None:
            raise self.fail(key, 'missing')
        if not isinstance(value, str) or not value:
            raise self.fail(key, f'expected a non-empty string, got {value!r}')
        return value

    def opt_text(self, key: str) -> str | None:
        return self.text(key) if self.has(key) else None

    def number(self, key: str, default: float, low: float = -math.inf, high: float = math.inf) -> float:
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(key, f'expected a finite number, got {value!r}')
        if not low <= value <= high:
            raise self.fail(key, f'{value!r} is outside [{low:g}, {high:g}]')
        return float(value)

    def integer(self, key: str, default: int | None = None, low: int = 1) -> int:
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f'expected an integer, got {value!r}')
        if value < low:
            raise self.fail(key, f'{value!r} is below {low}')
        return value

    def flag(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(key, f'expected true or false, got {value!r}')
        return value

    def vector(self, key: str, length: int, default: list[float] | None = None) -> tuple[float, ...]:
        value = self.data.get(key, default)
        if value is None:
            raise self.fail(key, 'missing')
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.fail(key, f'expected a list of {length} numbers, got {value!r}')
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise self.fail(key, f'expected a list of {length} finite numbers, got {value!r}')
        return tuple(float(v) for v in value)

    def path_value(self, key: str, base: Path) -> Path:
        return (base / self.text(key)).resolve()


def parse_axes(reader: FieldReader, key: str) -> np.ndarray:
    value = reader.data.get(key, ['x', 'y', 'z'])
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise reader.fail(key, f'expected three axis names like [x, -y, -z], got {value!r}')
    matrix = np.zeros((3, 3))
    for row, item in enumerate(value):
        text = str(item).strip().lower()
        sign = -1.0 if text.startswith('-') else 1.0
        name = text.lstrip('+-')
        if name not in ('x', 'y', 'z'):
            raise reader.fail(key, f'{item!r} is not one of x, y, z, -x, -y, -z')
        matrix[row, 'xyz'.index(name)] = sign
    if abs(abs(np.linalg.det(matrix)) - 1.0) > 1e-9:
        raise reader.fail(key, f'{value!r} uses a chip axis twice')
    return matrix


def parse_color(reader: FieldReader, key: str) -> tuple[int, int, int]:
    value = reader.data.get(key)
    if value is None:
        raise reader.fail(key, 'missing (RGB, 0..255)')
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in value)
    ):
        raise reader.fail(key, f'expected [r, g, b] integers 0..255, got {value!r}')
    return (int(value[0]), int(value[1]), int(value[2]))
