"""The scripted policy server as a graph node, so a graph file can hold the whole closed loop.

Wraps :func:`vt_policy_bridge.openpi.scripted.scripted_server` (the same server as ``vt-policy
serve-scripted``): a websocket server on ``host:port`` speaking openpi's protocol, answering every
observation with the next chunk of the approach-grasp-lift script. It has no topics; it runs on
its own thread from construction to :meth:`shutdown`.

Parameters: ``host`` (default 127.0.0.1), ``port`` (default 18765), ``latency_ms`` (default 0).
"""

from __future__ import annotations

import dataclasses

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.openpi.scripted import scripted_server
from vt_runtime.context import NodeContext
from vt_runtime.params import declare_params, param


@dataclasses.dataclass(frozen=True)
class Params:
    host: str = param('127.0.0.1', 'address to listen on', read_only=True)
    port: int = param(18765, 'TCP port to listen on (the bridge\'s policy_port)', range=(1, 65535), read_only=True)
    latency_ms: float = param(0.0, 'extra delay before every reply, ms (a slow model)', range=(0.0, 10000.0),
                              read_only=True)


class ScriptedPolicyNode:
    """Serves the scripted policy while the graph runs.

    :raises ConfigError: naming ``port`` when it cannot listen there (e.g. already in use).
    """

    def __init__(self, ctx: NodeContext) -> None:
        self.params = p = declare_params(ctx, Params)
        self.server = scripted_server(p.host, p.port, p.latency_ms)
        try:
            self.server.start()
        except OSError as exc:
            raise ConfigError(f'node {ctx.name!r} parameters', 'port',
                              f'cannot listen on {p.host}:{p.port}: {exc.strerror or exc}') from None
        ctx.get_logger().info(f'scripted policy on ws://{p.host}:{self.server.port} (latency {p.latency_ms:g} ms)')

    def shutdown(self) -> None:
        self.server.stop()
