"""openpi's wire format: msgpack with numpy arrays, byte-identical to ``openpi_client.msgpack_numpy``.

An array travels as a map ``{b'__ndarray__': True, b'data': <raw bytes>, b'dtype': <dtype.str>,
b'shape': [...]}`` and a numpy scalar as ``{b'__npgeneric__': True, b'data': <item>, b'dtype': ...}``,
keys in exactly that order, so our frames and openpi-client's are the same bytes (a test packs
both ways and compares). Object, void and complex arrays are refused as openpi refuses them:
they would need pickle on the other side.

Unlike openpi-client, decoding validates what it receives: a frame that is not msgpack, an
array whose byte count disagrees with its shape and dtype, or a reply that is not a map raises
:class:`~vt_policy_bridge.errors.ProtocolError` naming the field and offset, instead of an
``IndexError`` deep in numpy.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

from vt_policy_bridge.errors import ProtocolError

_ARRAY_KEY = b'__ndarray__'
_GENERIC_KEY = b'__npgeneric__'
_REFUSED_KINDS = ('V', 'O', 'c')


def _encode(obj: Any) -> Any:
    """msgpack ``default`` hook: numpy arrays and scalars -> tagged maps (openpi's layout)."""
    if isinstance(obj, (np.ndarray, np.generic)) and obj.dtype.kind in _REFUSED_KINDS:
        raise ProtocolError(f'cannot send numpy dtype {obj.dtype} (object, void and complex need pickle)')
    if isinstance(obj, np.ndarray):
        return {_ARRAY_KEY: True, b'data': obj.tobytes(), b'dtype': obj.dtype.str, b'shape': obj.shape}
    if isinstance(obj, np.generic):
        return {_GENERIC_KEY: True, b'data': obj.item(), b'dtype': obj.dtype.str}
    raise TypeError(f'cannot serialize {type(obj).__name__} {obj!r:.80}')


def _decode(obj: dict[Any, Any]) -> Any:
    """msgpack ``object_hook``: tagged maps -> numpy arrays/scalars, validated."""
    if _ARRAY_KEY in obj:
        try:
            dtype = np.dtype(obj[b'dtype'])
            shape = tuple(int(n) for n in obj[b'shape'])
            data = obj[b'data']
        except (KeyError, TypeError, ValueError) as exc:
            raise ProtocolError(f'ndarray map is malformed ({type(exc).__name__}: {exc})') from None
        if dtype.kind in _REFUSED_KINDS:
            raise ProtocolError(f'ndarray dtype {dtype} is refused (needs pickle)')
        expected = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if not isinstance(data, (bytes, bytearray)) or len(data) != expected:
            got = len(data) if isinstance(data, (bytes, bytearray)) else type(data).__name__
            raise ProtocolError(f'ndarray data has {got} bytes, shape {shape} dtype {dtype.str} needs {expected}')
        return np.ndarray(buffer=data, dtype=dtype, shape=shape)
    if _GENERIC_KEY in obj:
        try:
            return np.dtype(obj[b'dtype']).type(obj[b'data'])
        except (KeyError, TypeError, ValueError) as exc:
            raise ProtocolError(f'npgeneric map is malformed ({type(exc).__name__}: {exc})') from None
    return obj


class Packer:
    """A reusable packer (one per connection, as openpi's client and server keep one)."""

    def __init__(self) -> None:
        self._packer = msgpack.Packer(default=_encode)

    def pack(self, obj: Any) -> bytes:
        """Serialize ``obj`` (dicts, lists, str, numbers, numpy arrays and scalars)."""
        try:
            return self._packer.pack(obj)
        except (TypeError, ValueError) as exc:
            raise ProtocolError(f'cannot pack the request: {exc}') from None


def packb(obj: Any) -> bytes:
    """One-shot :meth:`Packer.pack`."""
    return Packer().pack(obj)


def unpackb(data: bytes, what: str = 'frame') -> Any:
    """Decode one binary frame; :class:`ProtocolError` names ``what`` and the failing offset."""
    try:
        return msgpack.unpackb(data, object_hook=_decode)
    except ProtocolError as exc:
        raise ProtocolError(f'{what}: {exc}') from None
    except msgpack.ExtraData as exc:
        raise ProtocolError(f'{what}: {len(data) - len(exc.extra)} bytes decoded, '
                            f'{len(exc.extra)} trailing bytes at offset {len(data) - len(exc.extra)}') from None
    except (msgpack.UnpackException, ValueError, TypeError) as exc:
        raise ProtocolError(f'{what} of {len(data)} bytes is not msgpack: {type(exc).__name__}: {exc}') from None


def unpack_map(data: bytes, what: str) -> dict[str, Any]:
    """Decode a frame that must be a map with string keys (metadata, observations, replies)."""
    obj = unpackb(data, what)
    if not isinstance(obj, dict):
        raise ProtocolError(f'{what}: expected a map, got {type(obj).__name__}')
    return obj
