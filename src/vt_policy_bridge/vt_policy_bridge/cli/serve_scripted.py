"""Serve the scripted approach-grasp-lift over openpi's protocol (a test peer, not a policy).

Sends the metadata first on every connection, accepts observations with any keys, and answers
each with a (10, 7) float32 chunk under ``actions``; the script advances with the requests on a
connection and starts over on a new one. ``--latency-ms`` delays every reply (a slow model).

Example::

    vt-policy serve-scripted --port 8000 --latency-ms 300
"""

from __future__ import annotations

import argparse
import dataclasses
import logging

from vt_policy_bridge.openpi.scripted import scripted_server

_LOG = logging.getLogger('vt.policy.cli')


@dataclasses.dataclass(frozen=True)
class ServeConfig:
    port: int
    host: str = '127.0.0.1'
    latency_ms: float = 0.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--port', type=int, required=True, help='TCP port to listen on (0: any free port)')
    parser.add_argument('--host', default='127.0.0.1',
                        help='address to bind (default 127.0.0.1; 0.0.0.0 to serve the robot PC)')
    parser.add_argument('--latency-ms', type=float, default=0.0,
                        help='extra delay before every reply, milliseconds (default 0)')


def run(args: argparse.Namespace) -> int:
    config = ServeConfig(args.port, args.host, args.latency_ms)
    if config.latency_ms < 0:
        _LOG.error('--latency-ms must be >= 0, got %s', config.latency_ms)
        return 2
    server = scripted_server(config.host, config.port, config.latency_ms)
    try:
        server.start()
    except OSError as exc:
        _LOG.error('cannot listen on %s:%d: %s', config.host, config.port, exc.strerror or exc)
        return 1
    _LOG.info('scripted policy on ws://%s:%d (latency %g ms); Ctrl-C stops', config.host, server.port,
              config.latency_ms)
    try:
        while True:
            server_thread_alive = server.wait(1.0)
            if not server_thread_alive:
                return 1
    except KeyboardInterrupt:
        _LOG.info('stopping after %d connections, %d requests', server.connections, server.requests)
    finally:
        server.stop()
    return 0


def main(argv: list[str] | None = None) -> int:
    from vt_policy_bridge.cli import main as vt_policy

    return vt_policy(['serve-scripted', *(argv or [])])
