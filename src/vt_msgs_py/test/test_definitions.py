"""The TaxelArray definition we ship is the interface package's, and its CDR is what ROS tools produce.

mcap-ros2-support has its own CDR encoder and decoder, written independently of rosbags; if
both produce the same bytes from the same definition text, a TaxelArray we record decodes in
Foxglove, ``ros2 bag`` and rclpy, and theirs decode here.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import (
    TAXEL_ARRAY,
    deserialize,
    msg_class,
    new_message,
    register_service,
    serialize,
    taxel_array_definition,
    typestore,
)

INTERFACE_MSG = Path(__file__).resolve().parents[2] / 'vt_msgs' / 'msg' / 'TaxelArray.msg'


def _plain_taxel_array() -> dict:
    """A TaxelArray as nested dicts, the form mcap-ros2-support's encoder accepts (no rosbags involved)."""
    taxels = []
    for p, pad in enumerate(('left', 'right')):
        for i in range(3):
            taxels.append(
                {
                    'header': {
                        'stamp': {'sec': 1_700_000_123, 'nanosec': 456_789_012},
                        'frame_id': f'{pad}_pad',
                    },
                    'wrench': {
                        'force': {'x': 0.5 * i - p, 'y': -0.25 * i, 'z': 1e-3 * (i + 1)},
                        'torque': {'x': 0.0, 'y': 0.0, 'z': 0.0},
                    },
                }
            )
    return {
        'header': {'stamp': {'sec': 1_700_000_123, 'nanosec': 456_789_012}, 'frame_id': 'gripper'},
        'pads': ['left', 'right'],
        'taxels_per_pad': 3,
        'normalized': True,
        'taxels': taxels,
    }


def _typestore_message(plain: dict):
    """The same message built from the typestore's dataclasses."""
    time_cls = msg_class('builtin_interfaces/msg/Time')
    header_cls = msg_class('std_msgs/msg/Header')
    vector_cls = msg_class('geometry_msgs/msg/Vector3')

    def header(h: dict):
        return header_cls(stamp=time_cls(**h['stamp']), frame_id=h['frame_id'])

    taxels = [
        msg_class('geometry_msgs/msg/WrenchStamped')(
            header=header(t['header']),
            wrench=msg_class('geometry_msgs/msg/Wrench')(
                force=vector_cls(**t['wrench']['force']), torque=vector_cls(**t['wrench']['torque'])
            ),
        )
        for t in plain['taxels']
    ]
    return msg_class(TAXEL_ARRAY)(
        header=header(plain['header']),
        pads=list(plain['pads']),
        taxels_per_pad=plain['taxels_per_pad'],
        normalized=plain['normalized'],
        taxels=taxels,
    )


def test_packaged_definition_is_the_interface_package_file_byte_for_byte() -> None:
    packaged = resources.files('vt_msgs_py').joinpath('msg/TaxelArray.msg').read_bytes()
    assert packaged == INTERFACE_MSG.read_bytes()
    assert taxel_array_definition() == INTERFACE_MSG.read_text()


def test_definition_declares_the_contract_fields_in_order() -> None:
    fields = [(name, spec) for name, spec in typestore().fielddefs[TAXEL_ARRAY][1]]
    assert [name for name, _ in fields] == ['header', 'pads', 'taxels_per_pad', 'normalized', 'taxels']
    assert fields[2][1][1] == ('uint32', 0)
    assert fields[3][1][1] == ('bool', 0)
    assert fields[4][1][1][0][1] == 'geometry_msgs/msg/WrenchStamped'


def test_typestore_round_trip_preserves_every_field() -> None:
    msg = _typestore_message(_plain_taxel_array())
    back = deserialize(serialize(msg), TAXEL_ARRAY)
    assert back.pads == ['left', 'right']
    assert back.taxels_per_pad == 3
    assert back.normalized is True
    assert back.header.stamp.sec == 1_700_000_123
    assert back.header.stamp.nanosec == 456_789_012
    assert [t.header.frame_id for t in back.taxels] == ['left_pad'] * 3 + ['right_pad'] * 3
    forces = np.array([(t.wrench.force.x, t.wrench.force.y, t.wrench.force.z) for t in back.taxels])
    expected = np.array([(t.wrench.force.x, t.wrench.force.y, t.wrench.force.z) for t in msg.taxels])
    assert np.array_equal(forces, expected)
    assert serialize(back) == serialize(msg)


def test_cdr_matches_mcap_ros2_encoder_for_the_generated_definition() -> None:
    text, _md5 = typestore().generate_msgdef(TAXEL_ARRAY, ros_version=2)
    assert 'MSG: geometry_msgs/WrenchStamped' in text
    encoders = serialize_dynamic(TAXEL_ARRAY, text)
    plain = _plain_taxel_array()
    theirs = encoders[TAXEL_ARRAY](plain)
    ours = serialize(_typestore_message(plain))
    assert ours == theirs


def test_mcap_ros2_decodes_our_bytes_and_we_decode_theirs() -> None:
    text, _md5 = typestore().generate_msgdef(TAXEL_ARRAY, ros_version=2)
    plain = _plain_taxel_array()
    decoded = generate_dynamic(TAXEL_ARRAY, text)[TAXEL_ARRAY](serialize(_typestore_message(plain)))
    assert list(decoded.pads) == plain['pads']
    assert decoded.taxels_per_pad == 3
    assert decoded.taxels[4].header.frame_id == 'right_pad'
    assert decoded.taxels[4].wrench.force.x == plain['taxels'][4]['wrench']['force']['x']

    theirs = serialize_dynamic(TAXEL_ARRAY, text)[TAXEL_ARRAY](plain)
    back = deserialize(theirs, TAXEL_ARRAY)
    assert back.taxels[5].wrench.force.z == plain['taxels'][5]['wrench']['force']['z']
    assert back.header.frame_id == 'gripper'


def test_register_service_adds_both_halves_and_refuses_bad_text() -> None:
    register_service('vt_test_pkg/srv/Echo', 'string text\n', 'string text\nbool ok\n')
    request = new_message('vt_test_pkg/srv/Echo_Request', text='hi')
    response = new_message('vt_test_pkg/srv/Echo_Response')
    assert request.text == 'hi' and response.ok is False and response.text == ''
    assert deserialize(serialize(request), 'vt_test_pkg/srv/Echo_Request').text == 'hi'
    with pytest.raises(ConversionError, match=r'vt_test_pkg/srv/Broken_Request: the definition does not parse'):
        register_service('vt_test_pkg/srv/Broken', 'int32[ a\n', '')
    with pytest.raises(ConversionError, match='has no field'):
        new_message('vt_test_pkg/srv/Echo_Request', nope=1)


def test_every_packaged_message_is_registered_and_round_trips() -> None:
    folder = resources.files('vt_msgs_py').joinpath('msg')
    shipped = sorted(e.name[:-4] for e in folder.iterdir() if e.name.endswith('.msg'))
    assert 'TaxelArray' in shipped
    for name in shipped:
        msgtype = f'vt_msgs/msg/{name}'
        assert msgtype in typestore().fielddefs, msgtype
        msg = new_message(msgtype)
        assert type(deserialize(serialize(msg), msgtype)).__name__ == type(msg).__name__
        # the interface package generates the same file
        assert (INTERFACE_MSG.parent / f'{name}.msg').read_bytes() == folder.joinpath(f'{name}.msg').read_bytes()
