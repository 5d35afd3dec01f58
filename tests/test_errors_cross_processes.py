"""Every deliberate error survives pickling, as it must to come back from a worker process.

Replay and export run inputs in worker pools; a worker's exception is pickled to the parent.
An exception whose ``__init__`` takes its parts (``ConfigError(source, field, problem)``) cannot
be rebuilt from its message alone, and the pool's result thread died on it, leaving the parent
waiting forever. This walks every ``VtError`` subclass in the workspace, builds one from its
constructor's signature, and round-trips it through pickle.
"""

from __future__ import annotations

import importlib
import inspect
import pickle
import typing
from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError, VtError

SRC = Path(__file__).resolve().parents[1] / 'src'
#: modules that define errors, imported so that every subclass is registered
MODULES = ['vt_msgs_py.errors', 'vt_msgs_py.bag.damage', 'vt_runtime.names', 'vt_runtime.cli.graph_run', 'vt_sensor_driver.errors',
           'vt_overlay.kinematics', 'vt_overlay.replay_runner', 'vt_policy_bridge.errors', 'vt_sim.errors',
           'vt_dataset.errors', 'vt_pad_mold.errors']
SAMPLES = {str: 'x.yaml', int: 3, float: 1.5, bool: True}


def all_errors() -> list[type[VtError]]:
    for name in MODULES:
        importlib.import_module(name)
    found, todo = [], [VtError]
    while todo:
        cls = todo.pop()
        found.append(cls)
        todo.extend(cls.__subclasses__())
    # only the listed modules' classes: the same list whatever else this process imported first
    # (pytest-xdist workers must collect the same tests)
    return sorted({c for c in found if c.__module__ in MODULES}, key=lambda c: f'{c.__module__}.{c.__qualname__}')


def build(cls: type[VtError]) -> VtError:
    """An instance from dummy values of the types its ``__init__`` declares."""
    if cls.__init__ is BaseException.__init__:
        return cls('something went wrong')
    hints = typing.get_type_hints(cls.__init__)
    args = []
    for name, param in inspect.signature(cls.__init__).parameters.items():
        if name == 'self' or param.default is not inspect.Parameter.empty:
            continue
        hint = hints.get(name, str)
        options = typing.get_args(hint) or (hint,)
        chosen = next((o for o in options if o in SAMPLES), None)
        if chosen is not None:
            args.append(SAMPLES[chosen])
        elif typing.get_origin(hint) is list or list in options:
            args.append(['a', 'b'])
        else:
            pytest.fail(f'{cls.__qualname__}.__init__({name}: {hint}): no sample value for this type')
    return cls(*args)


@pytest.mark.parametrize('cls', all_errors(), ids=lambda c: c.__qualname__)
def test_every_error_comes_back_from_a_worker_whole(cls: type[VtError]) -> None:
    error = build(cls)
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is cls and str(back) == str(error) and back.args == error.args
    assert back.__dict__ == error.__dict__


def test_the_walk_sees_the_errors_that_take_their_parts() -> None:
    names = {c.__qualname__ for c in all_errors()}
    assert {'ConfigError', 'JointStateError', 'StaleObservationError', 'TransportError', 'TableError'} <= names
    assert pickle.loads(pickle.dumps(ConfigError('rig.yaml', 'cameras', 'none'))).field == 'cameras'


def test_every_module_that_subclasses_vterror_is_walked() -> None:
    """A new module defining errors must join MODULES, or its errors go unchecked."""
    import re

    defining = set()
    for path in SRC.glob('*/*/**/*.py'):
        if '/test/' in path.as_posix():
            continue
        if re.search(r'^class \w+\((VtError|ConfigError|BagError|ConversionError)\)', path.read_text(), re.M):
            package_root = path.relative_to(SRC).parts[1:]
            defining.add('.'.join(package_root).removesuffix('.py'))
    assert 'vt_msgs_py.errors' in defining and 'vt_runtime.cli.graph_run' in defining  # the scan finds them
    assert defining <= set(MODULES), sorted(defining - set(MODULES))
