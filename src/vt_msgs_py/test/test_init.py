"""The package's top-level names: every one resolves to its home module's object, and the cheap
import stays cheap (no OpenCV, no mcap) until a converter or bag name is used."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import vt_msgs_py


@pytest.mark.parametrize('name', vt_msgs_py.__all__)
def test_every_exported_name_is_its_home_modules_object(name: str) -> None:
    value = getattr(vt_msgs_py, name)
    homes = ('vt_msgs_py.errors', 'vt_msgs_py.typestore', 'vt_msgs_py.convert', 'vt_msgs_py.bag',
             'vt_msgs_py.testing')
    owners = [m for m in homes if getattr(importlib.import_module(m), name, None) is value]
    assert owners, f'{name} is not the object of any home module'
    assert name in dir(vt_msgs_py)


def test_unknown_names_raise_attribute_error() -> None:
    with pytest.raises(AttributeError, match='no attribute'):
        vt_msgs_py.no_such_name  # noqa: B018


def test_import_is_cheap_until_a_converter_or_bag_name_is_used() -> None:
    code = (
        'import sys, vt_msgs_py\n'
        'assert "cv2" not in sys.modules and "mcap" not in sys.modules, sorted(sys.modules)\n'
        'cls = vt_msgs_py.msg_class(vt_msgs_py.TAXEL_ARRAY)\n'
        'assert "cv2" not in sys.modules\n'
        'import numpy as np\n'
        'msg = vt_msgs_py.numpy_to_taxels(np.zeros((1, 2, 3)), ["left"], False, 5)\n'
        'assert isinstance(msg, cls) and vt_msgs_py.stamp_to_ns(msg.header.stamp) == 5\n'
        'assert callable(vt_msgs_py.open_bag) and "mcap" in sys.modules\n'
    )
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
