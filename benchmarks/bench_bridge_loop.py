"""Bridge control loop: tick jitter at 10 Hz and the steps that waited per 200-step episode
against a policy server with 300 ms latency, sync vs async, beside a naive blocking loop.

The bridge node runs in the in-process executor on the wall clock with the dry-run arm and two
synthetic 640x480 cameras at 30 Hz; the policy is ``vt-policy serve-scripted --latency-ms 300``
in its own process (on the robot the server is another machine: in this process its websocket
threads would compete with the control timer for the GIL). The process is prepared as ``bridge_node``'s ``main()`` prepares it
(:func:`~vt_policy_bridge.bridge_node.prepare_process`: long-lived objects frozen out of the
garbage collector, a 0.5 ms GIL switch interval). The naive baseline is openpi's example loop: infer when the plan is empty
(blocking), execute one step, sleep the rest of the period.

A second table goes beyond half the chunk (``--beyond-ms``, 700 ms): async with one connection,
with as many as :func:`~vt_policy_bridge.chunking.connections_needed` says to a server that
computes connections in parallel (replicas), and with as many to a server that computes one
request at a time, as openpi's does.

Run: .venv/bin/python benchmarks/bench_bridge_loop.py [--steps 200] [--latency-ms 300] [--beyond-ms 700]
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from vt_msgs_py.convert import numpy_to_image
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.bridge_node import BridgeNode, prepare_process
from vt_policy_bridge.chunking import connections_needed, reply_steps
from vt_policy_bridge.errors import PolicyConnectionError
from vt_policy_bridge.openpi.client import ClientConfig, PolicyClient
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'config' / 'urdf' / 'xarm7_vt.urdf'
PERIOD_S = 0.1


class TimedBridge(BridgeNode):
    """The bridge node, recording the wall time of every control tick of a running episode."""

    def __init__(self, ctx) -> None:
        self.tick_times: list[float] = []
        super().__init__(ctx)

    def _on_control_tick(self) -> None:
        if self.episode is not None and self.episode.state.value == 'running':
            self.tick_times.append(time.perf_counter())
        super()._on_control_tick()


# a scripted server computing one request at a time across connections (openpi's behaviour); the
# CLI's contract has no such flag, so the serial variant runs this instead
SERIAL_SERVER = (
    'import sys\n'
    'from vt_policy_bridge.openpi.scripted import scripted_server\n'
    'server = scripted_server(port=int(sys.argv[1]), latency_ms=float(sys.argv[2]), serial=True).start()\n'
    'while server.wait(1.0):\n'
    '    pass\n'
)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def served(latency_ms: float, serial: bool = False) -> Iterator[int]:
    """``vt-policy serve-scripted --port P --latency-ms L`` in a subprocess; yields P once it answers."""
    port = _free_port()
    command = ([sys.executable, '-c', SERIAL_SERVER, str(port), str(latency_ms)] if serial else
               [sys.executable, '-m', 'vt_policy_bridge.cli', 'serve-scripted', '--port', str(port),
                '--latency-ms', str(latency_ms)])
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        client = PolicyClient(ClientConfig(port=port, connect_timeout_s=1.0, backoff_initial_s=0.05,
                                           backoff_max_s=0.2))
        deadline = time.monotonic() + 30.0
        while not client.connected:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f'the scripted server did not come up: {" ".join(command)}')
            try:
                client.connect()
            except PolicyConnectionError:
                time.sleep(0.1)
        client.close()
        yield port
    finally:
        proc.terminate()
        proc.wait(10)


def run_bridge(mode: str, steps: int, latency_ms: float, connections: int = 1,
               serial: bool = False) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp, served(latency_ms, serial) as port:
        tasks = Path(tmp) / 'tasks.yaml'
        tasks.write_text(f'bench: {{title: Bench, step_budget: {steps}, action_scale: 0.1, stages: [pick], '
                         'prompt: bench}\n')
        with Executor(realtime=True) as ex:
            node = ex.spawn(TimedBridge, 'bridge_node', parameters={
                'urdf_path': str(URDF), 'policy_port': port, 'execution_mode': mode, 'zero_service': '',
                'record_dir': '', 'tasks_file': str(tasks), 'max_hold_s': 0.0, 'infer_timeout_s': 5.0,
                'policy_connections': connections})
            cams = ex.create_context('cameras')
            topics = [slot.topic for slot in node.schema.images]
            pubs = [cams.create_publisher('sensor_msgs/msg/Image', t, RELIABLE) for t in topics]
            frame = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
            cams.create_timer(1 / 30, lambda: [p.publish(numpy_to_image(frame, 'rgb8', stamp_ns=ex.now_ns()))
                                               for p in pubs])
            ex.spin_for(0.5)
            client = cams.create_client('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode')
            answer = client.call_async(new_message('vt_msgs/srv/StartEpisode_Request', task='bench'))
            ex.spin_until(answer.done, 10.0)
            episode = node.episode
            start = time.perf_counter()
            ex.spin_until(lambda: episode.state.ended, steps * PERIOD_S * 4 + 30)
            wall = time.perf_counter() - start
            summary = episode.summary()
    return {**timing(np.array(node.tick_times)), 'steps': summary['step'], 'waited': summary['steps_waited'],
            'wall_s': wall, 'interventions': sum(summary['interventions'].values())}


def timing(ticks: np.ndarray) -> dict[str, float]:
    """Interval error |dt - period|, lateness against the tick grid (mod one period, so a skipped
    period does not shift every later tick), and the ticks missed (intervals over 1.5 periods)."""
    intervals = np.diff(ticks)
    phase = np.mod(ticks - ticks[0] + PERIOD_S / 2, PERIOD_S) - PERIOD_S / 2
    return {'interval_err_p50_ms': float(np.percentile(np.abs(intervals - PERIOD_S), 50) * 1000),
            'interval_err_p99_ms': float(np.percentile(np.abs(intervals - PERIOD_S), 99) * 1000),
            'lateness_p50_ms': float(np.percentile(phase, 50) * 1000),
            'lateness_p99_ms': float(np.percentile(phase, 99) * 1000),
            'missed': int(np.sum(np.round(intervals / PERIOD_S) - 1))}


def run_naive(steps: int, latency_ms: float) -> dict[str, float]:
    """openpi's example loop: blocking infer when the plan is empty, then one step per period."""
    frame = np.zeros((224, 224, 3), np.uint8)
    with served(latency_ms) as port:
        client = PolicyClient(ClientConfig(port=port, infer_timeout_s=5.0))
        client.connect()
        plan: list[np.ndarray] = []
        ticks = []
        start = time.perf_counter()
        for _ in range(steps):
            t0 = time.perf_counter()
            ticks.append(t0)
            if not plan:
                plan = list(client.infer({'observation/image': frame, 'observation/wrist_image': frame,
                                          'observation/state': np.zeros(8), 'prompt': 'bench'}).outputs['actions'])
            plan.pop(0)
            elapsed = time.perf_counter() - t0
            if elapsed < PERIOD_S:
                time.sleep(PERIOD_S - elapsed)
        wall = time.perf_counter() - start
        client.close()
    return {**timing(np.array(ticks)), 'steps': steps, 'waited': round(wall / PERIOD_S - steps), 'wall_s': wall,
            'interventions': 0}


def say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--steps', type=int, default=200, help='steps per episode (default 200)')
    parser.add_argument('--latency-ms', type=float, default=300.0, help='policy server latency (default 300)')
    parser.add_argument('--beyond-ms', type=float, default=700.0,
                        help='latency of the second table, beyond half the chunk (default 700; 0 skips it)')
    args = parser.parse_args()
    prepare_process()  # exactly what bridge_node's main() does: gc.freeze(), a 0.5 ms GIL switch interval
    rows = {'naive blocking loop': run_naive(args.steps, args.latency_ms),
            'bridge sync': run_bridge('sync', args.steps, args.latency_ms),
            'bridge async': run_bridge('async', args.steps, args.latency_ms)}
    say(f'control loop at 10 Hz, {args.steps}-step episode, server latency {args.latency_ms:g} ms, '
          f'10-step chunks (dry-run arm, 2 cameras 640x480 @ 30 Hz)')
    say(f'{"loop":20s} {"|dt-100ms| p50":>14s} {"p99":>9s} {"late p50":>9s} {"p99":>8s} {"missed":>6s} '
          f'{"waited":>6s} {"wall s":>6s}')
    for name, r in rows.items():
        say(f'{name:20s} {r["interval_err_p50_ms"]:11.2f} ms {r["interval_err_p99_ms"]:6.2f} ms '
              f'{r["lateness_p50_ms"]:6.2f} ms {r["lateness_p99_ms"]:5.2f} ms {r["missed"]:6d} {r["waited"]:6d} '
              f'{r["wall_s"]:6.1f}')
    say('target: tick jitter p99 <= 5 ms. late = tick start after its slot on the 10 Hz grid; missed = slots '
          'skipped; waited = ticks without an action because no chunk was ready (naive: periods lost to '
          'blocking inference)')
    if args.beyond_ms > 0:
        beyond(args.steps, args.beyond_ms)


def beyond(steps: int, latency_ms: float) -> None:
    """Async when the reply takes more than half the chunk: one connection, enough parallel ones, and
    as many to a server computing one request at a time (openpi's)."""
    needed = connections_needed(latency_ms / 1000.0, PERIOD_S, 10)
    if needed is None:
        say(f'\n{latency_ms:g} ms: a 10-step chunk would arrive spent; no number of connections helps')
        return
    rows = {'async, 1 connection': run_bridge('async', steps, latency_ms),
            f'async, {needed} parallel': run_bridge('async', steps, latency_ms, connections=needed),
            f'async, {needed} to serial': run_bridge('async', steps, latency_ms, connections=needed, serial=True)}
    first = reply_steps(latency_ms / 1000.0, PERIOD_S)
    say(f'\nbeyond half the chunk: server latency {latency_ms:g} ms, {steps}-step episode (the first chunk alone '
        f'costs {first} waits)')
    say(f'{"loop":24s} {"waited":>6s} {"p99 |dt-100ms|":>15s} {"wall s":>6s}')
    for name, r in rows.items():
        say(f'{name:24s} {r["waited"]:6d} {r["interval_err_p99_ms"]:12.2f} ms {r["wall_s"]:6.1f}')
    say('parallel: the scripted server answers each connection on its own thread (replicas); serial: one '
        'request at a time across connections, as openpi\'s server computes them')


if __name__ == '__main__':
    main()
