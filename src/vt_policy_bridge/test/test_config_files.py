"""The deployment parameter files under config/policy/ parse as ROS parameter files and fit the tables."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_policy_bridge.bridge_params import Params as BridgeParams
from vt_policy_bridge.evaluation.session_node import Params as SessionParams
from vt_policy_bridge.node_setup import backend_settings, build_schema, safety_limits
from vt_runtime.executor import Executor
from vt_runtime.param_files import load_params_file
from vt_runtime.params import declare_params

CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'policy'


@pytest.mark.parametrize('name', ['bridge_dry_run.yaml', 'bridge_xarm_sdk.yaml', 'bridge_xarm_ros2.yaml'])
def test_bridge_parameter_files(name):
    values = load_params_file(CONFIG / name, '/bridge_node')
    assert values and set(values) <= set(BridgeParams.__dataclass_fields__)
    with Executor() as ex:
        p = declare_params(ex.create_context('bridge_node', parameters=values), BridgeParams)
    build_schema(p.schema, p.image_topics)
    safety_limits(p)
    assert backend_settings(p) or p.backend == 'dry_run'


def test_eval_session_file():
    values = load_params_file(CONFIG / 'eval_session.yaml', '/eval_session')
    with Executor() as ex:
        p = declare_params(ex.create_context('eval_session', parameters=values), SessionParams)
    assert (p.condition, p.task, p.trials) == ('multi_arrows', 'transfer_tube', 30)
