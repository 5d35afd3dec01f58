"""Our msgpack-numpy framing is byte-identical to openpi-client's and refuses malformed frames."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from openpi_client import msgpack_numpy

from vt_policy_bridge.errors import ProtocolError
from vt_policy_bridge.openpi.protocol import Packer, packb, unpack_map, unpackb

SAMPLES = [
    {'observation/image': np.arange(224 * 224 * 3, dtype=np.uint8).reshape(224, 224, 3),
     'observation/state': np.linspace(-1, 1, 8), 'prompt': 'pick up the cube'},
    {'actions': np.ones((10, 7), dtype=np.float32), 'server_timing': {'infer_ms': 12.5}},
    {'a': np.float32(1.5), 'b': np.int64(-3), 'c': np.bool_(True), 'd': [1, 2.5, 'x', None]},
    {'empty': np.zeros((0, 7), dtype=np.float64), 'big_endian': np.arange(4, dtype='>i4')},
    {'nested': {'x': {'y': np.eye(3)}}, 'fortran': np.asfortranarray(np.arange(6.0).reshape(2, 3))},
]


@pytest.mark.parametrize('obj', SAMPLES)
def test_pack_is_byte_identical_to_openpi_client(obj):
    assert Packer().pack(obj) == msgpack_numpy.Packer().pack(obj)
    assert packb(obj) == msgpack_numpy.packb(obj)


@pytest.mark.parametrize('obj', SAMPLES)
def test_openpi_frames_decode_with_ours_and_back(obj):
    ours = unpackb(msgpack_numpy.packb(obj))
    theirs = msgpack_numpy.unpackb(packb(obj))
    for decoded in (ours, theirs):
        assert decoded.keys() == obj.keys()
    np.testing.assert_equal(ours, obj)
    np.testing.assert_equal(theirs, obj)


def test_arrays_keep_dtype_and_shape():
    arr = np.arange(12, dtype='<u2').reshape(3, 4)
    out = unpackb(packb({'x': arr}))['x']
    assert out.dtype == arr.dtype and out.shape == (3, 4)
    np.testing.assert_array_equal(out, arr)


@pytest.mark.parametrize('bad', [np.array([object()]), np.array([1 + 2j]), np.zeros(2, dtype=[('a', 'i4')])])
def test_pickle_only_dtypes_are_refused_like_openpi(bad):
    with pytest.raises(ProtocolError, match='cannot'):
        packb({'x': bad})
    with pytest.raises(ValueError, match='Unsupported dtype'):
        msgpack_numpy.packb({'x': bad})


def test_unknown_python_type_is_a_protocol_error():
    with pytest.raises(ProtocolError, match='cannot pack the request'):
        packb({'x': {1, 2}})


def test_truncated_array_data_names_the_byte_counts():
    frame = msgpack.packb({b'__ndarray__': True, b'data': b'\x00' * 10, b'dtype': '<f4', b'shape': (10, 7)})
    with pytest.raises(ProtocolError, match=r'reply: ndarray data has 10 bytes, shape \(10, 7\) dtype <f4 needs 280'):
        unpackb(frame, 'reply')


def test_garbage_and_trailing_bytes_are_reported_with_offsets():
    with pytest.raises(ProtocolError, match='reply of 3 bytes is not msgpack'):
        unpackb(b'\xc1\xc1\xc1', 'reply')
    with pytest.raises(ProtocolError, match='trailing bytes at offset 1'):
        unpackb(b'\x01\x02\x03', 'reply')


def test_reply_must_be_a_map():
    with pytest.raises(ProtocolError, match='metadata frame: expected a map, got list'):
        unpack_map(packb([1, 2]), 'metadata frame')


def test_malformed_array_map_is_reported():
    frame = msgpack.packb({b'__ndarray__': True, b'data': b''})
    with pytest.raises(ProtocolError, match='ndarray map is malformed'):
        unpackb(frame)
