"""Demonstration recording: raw streams of a running graph, one rosbag2 folder per episode.

The paper logs raw streams once (RGB, camera calibration, proprioception, raw magnetic flux,
gripper) and renders every input variant afterwards; so the recorder keeps exactly those and
nothing derived: Image / CompressedImage / CameraInfo / JointState / raw TaxelArray
(``normalized`` false) messages, on every topic except overlay outputs (``*image_overlay*``,
``/vt/tac_view``). An explicit topic list replaces the filter.

Episodes start and stop through ``std_srvs/Trigger`` services ``~/start`` and ``~/stop`` of the
recorder's own context (``/vt_dataset_recorder/start`` by default), or through :meth:`toggle`
(the CLI binds it to Enter on a TTY). Each episode is ``<out>/episode_NNNN`` (numbering continues
after existing episodes), written with :class:`~vt_msgs_py.bag.BagWriter`, with ``task``,
``operator`` and ``started_ns`` in its metadata's ``custom_data``.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.errors import VtError
from vt_runtime.executor import Executor

_LOG = logging.getLogger('vt.dataset.recorder')
RAW_TYPES = frozenset({
    'sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage', 'sensor_msgs/msg/CameraInfo',
    'sensor_msgs/msg/JointState', 'vt_msgs/msg/TaxelArray',
})
DERIVED_TOPICS = re.compile(r'(image_overlay|/vt/tac_view)')
_EPISODE = re.compile(r'^episode_(\d{4,})$')


def next_episode_index(folder: Path) -> int:
    """One past the highest ``episode_NNNN`` already in ``folder`` (0 for a new folder)."""
    if not folder.is_dir():
        return 0
    found = [int(m.group(1)) for p in folder.iterdir() if (m := _EPISODE.match(p.name))]
    return max(found) + 1 if found else 0


class EpisodeRecorder:
    """Taps an executor's message flow and writes the raw streams of each episode to its own bag.

    :param out_dir: where ``episode_NNNN`` folders go.
    :param task: the episode's task, stored as ``custom_data['task']`` (its prompt later).
    :param operator: who demonstrated, ``custom_data['operator']``.
    :param topics: record exactly these topics; ``None``: every raw stream (module docstring).
    """

    def __init__(self, out_dir: str | Path, task: str, operator: str = '',
                 topics: Iterable[str] | None = None) -> None:
        if not task.strip():
            raise VtError('a demonstration needs a task (--task "pick up the cube")')
        self.out_dir = Path(out_dir)
        self.task, self.operator = task, operator
        self.topics = frozenset(topics) if topics is not None else None
        self.episodes: list[Path] = []
        self.dropped: dict[str, int] = {}
        self._writer: BagWriter | None = None
        self._lock = threading.Lock()

    @property
    def recording(self) -> bool:
        return self._writer is not None

    def wants(self, topic: str, msg_type: str, msg: Any) -> bool:
        """Is this message part of the raw record?"""
        if self.topics is not None:
            return topic in self.topics
        if msg_type not in RAW_TYPES or DERIVED_TOPICS.search(topic):
            return False
        return not (msg_type == 'vt_msgs/msg/TaxelArray' and bool(getattr(msg, 'normalized', False)))

    def tap(self, topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        """Executor tap: write the message to the open episode (if any and if wanted)."""
        with self._lock:
            if self._writer is None or not self.wants(topic, msg_type, msg):
                return
            try:
                self._writer.write(topic, msg, stamp_ns, msgtype=msg_type)
            except VtError as exc:
                self.dropped[topic] = self.dropped.get(topic, 0) + 1
                _LOG.warning('episode %s: dropped a message on %s: %s', self._writer.folder.name, topic, exc)

    def start(self, now_ns: int) -> tuple[bool, str]:
        """Open a new episode; refused while one is open."""
        with self._lock:
            if self._writer is not None:
                return False, f'already recording {self._writer.folder}'
            folder = self.out_dir / f'episode_{next_episode_index(self.out_dir):04d}'
            self._writer = BagWriter(folder, custom_data={'task': self.task, 'operator': self.operator,
                                                          'started_ns': str(int(now_ns))})
            self._writer.open()
            _LOG.info('recording %s (task %r)', folder, self.task)
            return True, str(folder)

    def stop(self) -> tuple[bool, str]:
        """Close the open episode; refused when none is open."""
        with self._lock:
            if self._writer is None:
                return False, 'not recording'
            writer, self._writer = self._writer, None
            writer.finish()
            self.episodes.append(writer.folder)
            _LOG.info('episode %s: %d messages', writer.folder, writer.message_count)
            return True, f'{writer.folder}: {writer.message_count} messages'

    def toggle(self, now_ns: int) -> tuple[bool, str]:
        return self.stop() if self.recording else self.start(now_ns)

    def attach(self, executor: Executor, name: str = 'vt_dataset_recorder') -> Any:
        """Tap ``executor`` and serve ``~/start`` and ``~/stop`` (std_srvs/Trigger) on a context ``name``."""
        executor.add_tap(self.tap)
        ctx = executor.create_context(name)

        def serve(action: str) -> Any:
            def callback(request: Any, response: Any) -> Any:
                ok, message = self.start(ctx.now_ns()) if action == 'start' else self.stop()
                response.success, response.message = ok, message
                return response
            return callback

        ctx.create_service('std_srvs/srv/Trigger', '~/start', serve('start'))
        ctx.create_service('std_srvs/srv/Trigger', '~/stop', serve('stop'))
        return ctx
