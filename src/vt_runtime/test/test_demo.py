"""The replay demo on the real sample recording, with the overlay in the graph."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_msgs_py.bag import bag_info
from vt_runtime.demo import main

ROOT = Path(__file__).parents[3]


def test_demo_replays_the_sample_and_says_where_the_output_is(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    code = main(['--out', str(tmp_path), '--no-progress', '--bag', str(ROOT / 'data' / 'sample'),
                 '--graph', str(ROOT / 'config' / 'graph' / 'replay_sample.yaml')])
    printed = capsys.readouterr().out
    assert code == 0, printed
    (folder,) = tmp_path.iterdir()
    assert f'output: {folder}' in printed
    topics = bag_info(folder).topics
    assert topics['/camera/external/color/image_overlay'].count == 45
    assert topics['/camera/wrist/color/image_overlay/compressed'].count == 45
    assert topics['/vt/taxels/raw'].count == 150  # inputs nobody reads are copied too
    assert 'topic monitor' in printed and 'last /diagnostics of each node:' in printed
