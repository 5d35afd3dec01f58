"""Our service definitions exist twice (rosidl package and the ROS-free copy): they must be identical."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_msgs_py.typestore import new_message, vt_service_definitions

SRC = Path(__file__).resolve().parents[2]
SERVICES = ('StartEpisode', 'ScoreTrial')


@pytest.mark.parametrize('name', SERVICES)
def test_the_two_copies_are_byte_identical(name):
    rosidl = SRC / 'vt_msgs' / 'srv' / f'{name}.srv'
    python = SRC / 'vt_msgs_py' / 'vt_msgs_py' / 'srv' / f'{name}.srv'
    assert rosidl.read_bytes() == python.read_bytes()


def test_cmakelists_generates_them():
    text = (SRC / 'vt_msgs' / 'CMakeLists.txt').read_text()
    for name in SERVICES:
        assert f'"srv/{name}.srv"' in text


def test_typestore_registers_them_with_the_fields_the_bridge_uses():
    assert {'vt_msgs/srv/StartEpisode', 'vt_msgs/srv/ScoreTrial'} <= set(vt_service_definitions())
    request = new_message('vt_msgs/srv/StartEpisode_Request', prompt='p', task='lift', condition='c', trial=3)
    response = new_message('vt_msgs/srv/StartEpisode_Response', success=True, message='m', episode_id='e')
    score = new_message('vt_msgs/srv/ScoreTrial_Request', collision=True, note='n')
    assert (request.trial, response.episode_id, score.collision, len(score.stages)) == (3, 'e', True, 0)
