"""An evaluation session driven by keypresses (through a pipe) against the running bridge."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import numpy_to_compressed, numpy_to_image
from vt_policy_bridge.bridge_node import BridgeNode
from vt_policy_bridge.evaluation.report import aggregate, load_trials
from vt_policy_bridge.evaluation.session_node import EvalSessionNode, Phase
from vt_policy_bridge.openpi.scripted import scripted_server
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor


@pytest.fixture
def bridge(tmp_path, urdf_path):
    tasks = tmp_path / 'tasks.yaml'
    tasks.write_text('lift: {title: Lift, step_budget: 20, action_scale: 0.8, stages: [pick], prompt: lift}\n'
                     'long: {title: Long, step_budget: 5000, action_scale: 0.8, stages: [pick, place], prompt: go}\n')
    server = scripted_server().start()
    ex = Executor(realtime=True)
    cameras = ex.create_context('cameras')
    pubs = [cameras.create_publisher('sensor_msgs/msg/Image', '/camera/external/color/image_overlay', RELIABLE)]
    wrist = cameras.create_publisher('sensor_msgs/msg/CompressedImage', '/camera/wrist/color/image_overlay/compressed',
                                     RELIABLE)
    frame = np.zeros((224, 224, 3), np.uint8)
    cameras.create_timer(1 / 30, lambda: [p.publish(numpy_to_image(frame, 'rgb8', stamp_ns=ex.now_ns())) for p in pubs]
                         + [wrist.publish(numpy_to_compressed(frame, 'jpeg', stamp_ns=ex.now_ns()))])
    ex.spawn(BridgeNode, 'bridge_node', parameters={
        'urdf_path': str(urdf_path), 'policy_port': server.port, 'record_dir': str(tmp_path / 'episodes'),
        'tasks_file': str(tasks), 'control_rate_hz': 20.0, 'zero_service': '', 'status_rate_hz': 20.0})
    ex.spin_for(0.2)
    yield ex, tmp_path / 'episodes', tasks
    ex.shutdown()
    server.stop()


def test_keypress_session_scores_stages_and_collisions(bridge):
    ex, episodes, tasks = bridge
    read_fd, write_fd = os.pipe()
    keys = os.fdopen(read_fd, 'r')
    typed = os.fdopen(write_fd, 'w')
    out = io.StringIO()
    session = EvalSessionNode(ex.create_context('eval_session', parameters={
        'condition': 'multi_arrows', 'task': 'lift', 'trials': 2, 'first_trial': 10, 'tasks_file': str(tasks)}),
        keys=keys, out=out)

    def press(key: str, then: Phase) -> None:
        typed.write(key + '\n')
        typed.flush()
        assert ex.spin_until(lambda: session.phase is then, 10.0), out.getvalue()

    press('', Phase.RUNNING)            # Enter: trial 10 starts
    assert ex.spin_until(lambda: session.phase is Phase.SCORING, 10.0)
    press('x', Phase.SCORING)           # not an answer: asked again
    press('y', Phase.READY)             # pick succeeded -> scored, next trial
    press('', Phase.RUNNING)            # trial 11
    press('c', Phase.DONE)              # collision: failed at once; the session is complete
    typed.close()
    transcript = out.getvalue()
    assert 'pick? [y/n]' in transcript and 'answer y or n' in transcript
    assert 'collision: trial failed' in transcript and 'session complete: 2 trials scored' in transcript
    assert [s['trial'] for s in session.scored] == [10, 11]
    records, unscored = load_trials([episodes])
    assert unscored == 0
    by_trial = {r.trial: r for r in records}
    assert by_trial[10].stage_success == {'pick': True} and not by_trial[10].collision
    assert by_trial[11].collision and by_trial[11].stage_success == {'pick': False}
    report = aggregate(records)
    assert report.counts[('multi_arrows', 'lift', 'pick')] == (1, 2)
    for folder in episodes.iterdir():
        assert [m.decode().condition for m in open_bag(folder, topics=['/vt/eval/trial'])] == [
            'multi_arrows']


def test_an_unknown_task_fails_naming_the_parameter(tmp_path):
    from vt_msgs_py.errors import ConfigError

    with Executor() as ex, pytest.raises(ConfigError, match="eval_session parameters: task: 'stack' is not one of"):
        ex.spawn(EvalSessionNode, 'eval_session', parameters={'task': 'stack'})
