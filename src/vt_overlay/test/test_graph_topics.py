"""Every graph file in config/graph wires the overlay's real outputs to its consumers.

A consumer subscribing to an overlay topic the overlay does not publish (``.../image_overlay``
where the rig's compressed wrist camera gives ``.../image_overlay/compressed``) gets no frame at
all, and nothing in the graph complains: on the robot the policy then has no valid observation.
The graphs are resolved exactly as ``vt-graph check`` does (:func:`vt_runtime.cli.graph_check.check_graph`:
the nodes constructed on an executor that never spins), with the hardware of the robot graph
swapped for stand-ins (the bridge's ``dry_run`` backend, a serial port that does not exist, the
sample's scale file), and every subscribed camera or overlay topic must then have a publisher in
the graph or be a camera input the graph's rig files declare (a camera driver outside the graph).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from overlay_testkit import REPO

from vt_overlay.rig import load_rig
from vt_runtime.cli.graph_check import CheckReport, check_graph
from vt_runtime.graph import load_graph, node_entry_points

GRAPHS = sorted((REPO / 'config' / 'graph').glob('*.yaml'))
#: graphs known to be miswired, with why; strict: the test fails as soon as one is fixed, so the mark goes too
CAMERA_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage', 'sensor_msgs/msg/CameraInfo')
#: a scale file that exists, for a driver whose lab scale file is not in the checkout
SAMPLE_SCALE = REPO / 'data' / 'sample' / 'scale.yaml'


def _stand_ins(path: Path) -> list[str]:
    """``--param`` overrides that keep the graph's nodes off real hardware (and off missing lab files)."""
    overrides = []
    for node in load_graph(path, check_nodes=False).nodes:
        values = node.resolved_parameters()
        who = node.fully_qualified_name.lstrip('/')
        if node.executable == 'bridge_node' and values.get('backend') not in ('sim', 'dry_run'):
            overrides.append(f'{who}.backend:=dry_run')  # no TCP connection to an arm
        if node.executable == 'driver_node' and str(values.get('port', '')).startswith('/dev/'):
            overrides.append(f'{who}.port:=/nonexistent/vt_graph_test_tty')
        scale = values.get('scale_file')
        if isinstance(scale, str) and scale and not (REPO / scale).is_file():
            overrides.append(f'{who}.scale_file:={SAMPLE_SCALE}')
    return overrides


def graph_problems(path: Path) -> list[str]:
    """Subscribed camera/overlay topics of ``path`` that nothing in the graph or its rigs provides."""
    graph = load_graph(path, check_nodes=False)
    installed = node_entry_points()
    missing = sorted({n.package for n in graph.nodes if n.package.replace('_', '-') not in installed})
    # the Makefile runs this file only in the venv that installs the whole workspace
    assert not missing, f'{path.name}: node packages not installed in this environment: {", ".join(missing)}'
    report: CheckReport = check_graph(path, params=_stand_ins(path))
    assert report.topics is not None
    rigs = [load_rig(REPO / values['rig']) for values in report.parameters.values() if values.get('rig')]
    inputs = {t for rig in rigs for cam in rig.cameras for t in (cam.image_topic, cam.info_topic) if t}
    overlay_outputs = {cam.overlay_topic for rig in rigs for cam in rig.cameras} | {'/vt/tac_view'}
    overlay_nodes = {fqn for fqn, cls in report.classes.items() if cls.endswith(':OverlayNode')}
    problems = []
    for topic, entry in report.topics.items():
        if not entry.subscribers:
            continue
        who = ', '.join(name for name, _ in entry.subscribers)
        looks_like_overlay = topic in overlay_outputs or 'image_overlay' in topic
        if looks_like_overlay and not {name for name, _ in entry.publishers} & overlay_nodes:
            published = sorted(t for t, e in report.topics.items()
                               if {name for name, _ in e.publishers} & overlay_nodes and e.msg_type in CAMERA_TYPES)
            problems.append(f'{path.name}: {who} subscribes to {topic} [{entry.msg_type}], which no overlay node '
                            f'publishes (the overlay publishes: {", ".join(published) or "nothing"})')
        elif entry.msg_type in CAMERA_TYPES and not entry.publishers and topic not in inputs:
            problems.append(f'{path.name}: {who} subscribes to {topic} [{entry.msg_type}]: no publisher in the '
                            f'graph, and not a camera input of its rig files ({", ".join(sorted(inputs)) or "none"})')
    return problems


def test_every_graph_file_is_checked() -> None:
    assert {p.name for p in GRAPHS} >= {'robot.yaml', 'sim_demo.yaml', 'replay_sample.yaml'}


@pytest.mark.parametrize('path', GRAPHS, ids=[p.name for p in GRAPHS])
def test_subscribed_camera_topics_have_a_source(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)  # graph parameters are relative to the checkout root
    assert graph_problems(path) == []


def test_a_bridge_on_the_uncompressed_name_of_a_compressed_camera_is_caught(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The robot graph as it was: the wrist observation on ``.../image_overlay`` (an Image nobody publishes)."""
    monkeypatch.chdir(REPO)
    text = (REPO / 'config' / 'graph' / 'robot.yaml').read_text()
    fixed = 'observation/wrist_image=/camera/wrist/color/image_overlay/compressed'
    assert fixed in text
    broken = tmp_path / 'robot.yaml'
    broken.write_text(text.replace(fixed, 'observation/wrist_image=/camera/wrist/color/image_overlay'))
    problems = graph_problems(broken)
    assert len(problems) == 1
    assert '/bridge subscribes to /camera/wrist/color/image_overlay [sensor_msgs/msg/Image]' in problems[0]
    assert '/camera/wrist/color/image_overlay/compressed' in problems[0]
