"""The scripted test peer: an approach-grasp-lift that advances with the requests on a connection.

Not a policy: it ignores the observation (any keys are accepted) and answers request ``n`` of a
connection with steps ``10n .. 10n+9`` of a fixed script, as a ``(10, 7)`` float32 chunk under
``'actions'`` in the ``visible_touch_xarm`` action convention (world-frame Δxyz in metres,
Δaxis-angle in radians, grasp -1 open / +1 close). A new connection starts the script over.

========  ===========  ==============================  =======
steps     phase        Δxyz per step                   grasp
========  ===========  ==============================  =======
0-29      approach     (0, 0, -APPROACH_STEP_M)        -1
30-39     grasp        0                               +1
40-69     lift         (0, 0, +LIFT_STEP_M)            +1
70-       hold         0                               +1
========  ===========  ==============================  =======
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vt_policy_bridge.openpi.server import PolicyServer

HORIZON = 10
ACTION_DIM = 7
APPROACH_STEPS = 30
GRASP_STEPS = 10
LIFT_STEPS = 30
APPROACH_STEP_M = 0.004
LIFT_STEP_M = 0.004

METADATA: dict[str, Any] = {
    'policy': 'vt-scripted',
    'description': 'scripted approach-grasp-lift test peer (not a policy)',
    'action_horizon': HORIZON,
    'action_dim': ACTION_DIM,
}


def scripted_step(step: int) -> np.ndarray:
    """Action ``step`` of the script (0-based), a (7,) float32 vector."""
    action = np.zeros(ACTION_DIM, dtype=np.float32)
    if step < APPROACH_STEPS:
        action[2] = -APPROACH_STEP_M
        action[6] = -1.0
        return action
    action[6] = 1.0
    lift_start = APPROACH_STEPS + GRASP_STEPS
    if lift_start <= step < lift_start + LIFT_STEPS:
        action[2] = LIFT_STEP_M
    return action


def scripted_chunk(request_index: int) -> np.ndarray:
    """The (10, 7) float32 chunk answering request ``request_index`` (0-based) of a connection."""
    first = request_index * HORIZON
    return np.stack([scripted_step(first + i) for i in range(HORIZON)])


def scripted_policy(observation: dict[str, Any], request_index: int) -> dict[str, Any]:
    """:data:`~vt_policy_bridge.openpi.server.PolicyFunction` of the script (observation ignored)."""
    del observation
    return {'actions': scripted_chunk(request_index)}


def scripted_server(host: str = '127.0.0.1', port: int = 0, latency_ms: float = 0.0,
                    serial: bool = False) -> PolicyServer:
    """A (not yet started) :class:`PolicyServer` answering with the script.

    :param latency_ms: delay before every reply, milliseconds.
    :param serial: compute one request at a time across connections, as openpi's server does
        (default: connections in parallel, like replicas).
    """
    return PolicyServer(scripted_policy, host=host, port=port, metadata=METADATA, latency_s=latency_ms / 1000.0,
                        serial=serial)
