"""Run one bridge episode in-process (no ROS): the bridge node, a backend, synthetic cameras.

For trying a policy server and the chunk execution without a robot: the bridge node runs in
the in-process executor on the wall clock, the schema's image topics get black frames at
``--camera-hz``, the tactile zero service is skipped, and the episode ends at the task's step
budget (or ``--steps``). Use ``dry_run`` (default) or a backend registered by another package.

Example::

    vt-policy serve-scripted --port 8000 --latency-ms 300 &
    vt-policy run --port 8000 --urdf xarm7.urdf --task lift --mode async --record-dir /tmp/episodes
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys

import numpy as np
from tqdm import tqdm

from vt_msgs_py.errors import VtError

_LOG = logging.getLogger('vt.policy.cli')


@dataclasses.dataclass(frozen=True)
class RunConfig:
    port: int
    urdf: str
    host: str = '127.0.0.1'
    task: str = 'lift'
    prompt: str = ''
    mode: str = 'async'
    schema: str = 'visible_touch_xarm'
    backend: str = 'dry_run'
    record_dir: str = ''
    camera_hz: float = 30.0
    steps: int = 0
    timeout_s: float = 600.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--port', type=int, required=True, help='policy server port')
    parser.add_argument('--host', default='127.0.0.1', help='policy server host (default 127.0.0.1)')
    parser.add_argument('--urdf', required=True, help='the robot URDF (for FK and the dry-run arm)')
    parser.add_argument('--task', default='lift', help='task preset: step budget and action scale (default lift)')
    parser.add_argument('--prompt', default='', help="language instruction (default: the task's prompt)")
    parser.add_argument('--mode', choices=('sync', 'async'), default='async', help='chunk execution (default async)')
    parser.add_argument('--schema', default='visible_touch_xarm', help='observation schema preset or YAML file')
    parser.add_argument('--backend', default='dry_run', help='robot backend (default dry_run)')
    parser.add_argument('--record-dir', default='', help='record the episode to MCAP under this folder')
    parser.add_argument('--camera-hz', type=float, default=30.0, help='synthetic camera rate, Hz (default 30)')
    parser.add_argument('--steps', type=int, default=0, help='end after this many steps (default: the budget)')
    parser.add_argument('--timeout-s', type=float, default=600.0, help='give up after this long, s (default 600)')


def run(args: argparse.Namespace) -> int:
    from vt_msgs_py.convert import numpy_to_compressed, numpy_to_image
    from vt_msgs_py.typestore import new_message
    from vt_policy_bridge.bridge_node import BridgeNode
    from vt_runtime.context import RELIABLE
    from vt_runtime.executor import Executor

    c = RunConfig(args.port, args.urdf, args.host, args.task, args.prompt, args.mode, args.schema, args.backend,
                  args.record_dir, args.camera_hz, args.steps, args.timeout_s)
    parameters = {'schema': c.schema, 'urdf_path': c.urdf, 'policy_host': c.host, 'policy_port': c.port,
                  'execution_mode': c.mode, 'backend': c.backend, 'record_dir': c.record_dir, 'zero_service': ''}
    with Executor(realtime=True) as ex:
        try:
            node = ex.spawn(BridgeNode, 'bridge_node', parameters=parameters)
        except VtError as exc:
            _LOG.error('%s', exc)
            return 1
        cameras = ex.create_context('synthetic_cameras')
        frame = np.zeros((224, 224, 3), dtype=np.uint8)
        topics = sorted({s.topic for s in node.schema.images})
        publishers = [(t.endswith('/compressed'), cameras.create_publisher(
            'sensor_msgs/msg/CompressedImage' if t.endswith('/compressed') else 'sensor_msgs/msg/Image', t, RELIABLE))
            for t in topics]

        def publish_frames() -> None:
            for compressed, publisher in publishers:  # the default schema's wrist topic is .../compressed
                publisher.publish(numpy_to_compressed(frame, 'jpeg', stamp_ns=ex.now_ns()) if compressed
                                  else numpy_to_image(frame, 'rgb8', stamp_ns=ex.now_ns()))

        cameras.create_timer(1.0 / c.camera_hz, publish_frames)
        ex.spin_for(0.3)
        client = cameras.create_client('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode')
        answer = client.call_async(new_message('vt_msgs/srv/StartEpisode_Request', prompt=c.prompt, task=c.task))
        if not ex.spin_until(answer.done, 10.0) or not answer.result().success:
            _LOG.error('episode did not start: %s', answer.result().message if answer.done() else 'no answer')
            return 1
        episode = node.episode
        budget = c.steps or episode.config.task.step_budget
        with tqdm(total=budget, unit='step', file=sys.stderr) as bar:
            def progressed() -> bool:
                bar.n = min(episode.steps_executed, budget)
                bar.refresh()
                return episode.state.ended or episode.steps_executed >= budget

            ex.spin_until(progressed, c.timeout_s)
        summary = episode.summary()
    sys.stdout.write(json.dumps(summary, indent=2) + '\n')
    return 0 if summary['step'] >= budget else 1


def main(argv: list[str] | None = None) -> int:
    from vt_policy_bridge.cli import main as vt_policy

    return vt_policy(['run', *(argv or [])])
