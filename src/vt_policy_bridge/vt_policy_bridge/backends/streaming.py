"""Servo-mode streaming: interpolate between 10 Hz policy targets and send setpoints at >= 100 Hz.

The xArm's servo mode (mode 1, ``set_servo_cartesian_aa``) executes only the latest setpoint,
with no interpolation and no speed limit: a 10 Hz target sent as is would be a jump every
100 ms. :class:`PoseInterpolator` turns each new target into a ramp from the current setpoint
(linear in position, geodesic in rotation) over one control period, and
:class:`ServoStreamer` samples it at ``rate_hz`` on its own thread and hands each setpoint to
the backend's sender. ``hold()`` freezes the setpoint where it is.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.failure_log import FailureStreak
from vt_policy_bridge.rotations import interpolate_rotation, rotation_angle

_LOG = logging.getLogger('vt.policy.streaming')


@dataclasses.dataclass(frozen=True)
class StreamLimit:
    """How fast a streamed setpoint may move: the safety layer's per-step limits over the control period.

    Every setpoint the arm is sent stays within this of the one before (:func:`limited`), whatever
    the ramp does: after a stalled send the ramp is ahead of the arm, and servo mode executes each
    setpoint at once (an unbounded step is a lunge).
    """

    translation_m_s: float
    rotation_rad_s: float

    @classmethod
    def from_steps(cls, translation_m: float, rotation_rad: float, period_s: float, margin: float = 1.25) -> StreamLimit:
        """From per-control-step limits (``max_step_translation_m``, ``max_step_rotation_rad``); the margin
        keeps the ramp's own motion at the cap (sampled with timer jitter) from being clamped."""
        return cls(margin * translation_m / period_s, margin * rotation_rad / period_s)


def limited(last: Pose, setpoint: Pose, dt_s: float, limit: StreamLimit | None) -> Pose:
    """``setpoint``, or the point on the way to it from ``last`` that ``limit`` allows in ``dt_s``."""
    if limit is None:
        return setpoint
    step = setpoint.position - last.position
    distance = float(np.linalg.norm(step))
    angle = rotation_angle(setpoint.rotation @ last.rotation.T)
    fraction = 1.0
    if distance > limit.translation_m_s * dt_s:
        fraction = limit.translation_m_s * dt_s / distance
    if angle > limit.rotation_rad_s * dt_s:
        fraction = min(fraction, limit.rotation_rad_s * dt_s / angle)
    if fraction >= 1.0:
        return setpoint
    return Pose(last.position + fraction * step, interpolate_rotation(last.rotation, setpoint.rotation, fraction))


class PoseInterpolator:
    """The setpoint at any time between the previous and the newest target.

    :param duration_s: how long a ramp to a new target lasts (the control period), seconds.
    """

    def __init__(self, duration_s: float) -> None:
        if not duration_s > 0:
            raise ValueError(f'interpolation duration must be positive, got {duration_s!r} s')
        self.duration_s = float(duration_s)
        self._start: Pose | None = None
        self._end: Pose | None = None
        self._t0 = 0.0
        self._ramp_s = self.duration_s  # this ramp's length (longer after a stall: see ramp_from)

    @property
    def ready(self) -> bool:
        return self._end is not None

    def reset(self, pose: Pose, now_s: float) -> None:
        """Stand still at ``pose`` (the measured pose after connecting)."""
        self._start = self._end = pose
        self._t0, self._ramp_s = now_s, self.duration_s

    def set_target(self, pose: Pose, now_s: float) -> None:
        """Ramp from wherever the setpoint is now to ``pose`` (over the control period, or what is left
        of a longer catch-up ramp, so that a new target does not speed the catch-up up)."""
        current = self.setpoint(now_s) if self.ready else pose
        remaining = self._t0 + self._ramp_s - now_s if self.ready else 0.0
        self._start, self._end, self._t0 = current, pose, now_s
        self._ramp_s = max(self.duration_s, remaining)

    def ramp_from(self, pose: Pose, now_s: float, duration_s: float) -> None:
        """Ramp from ``pose`` (the last setpoint the arm was sent) to the current target over ``duration_s``.

        After the stream stalled (a slow or lost answer) the setpoint kept moving while the arm did
        not; sending it as is would make the arm jump the whole stall's way in one servo step.
        """
        if self._end is not None:
            self._start, self._t0, self._ramp_s = pose, now_s, max(float(duration_s), self.duration_s)

    def hold(self, now_s: float) -> None:
        """Freeze at the current setpoint."""
        if self.ready:
            self.reset(self.setpoint(now_s), now_s)

    def setpoint(self, now_s: float) -> Pose:
        if self._start is None or self._end is None:
            raise BackendError('no setpoint yet: the interpolator was never reset to the measured pose')
        fraction = min(1.0, max(0.0, (now_s - self._t0) / self._ramp_s))
        if fraction >= 1.0:
            return self._end
        position = self._start.position + fraction * (self._end.position - self._start.position)
        return Pose(position, interpolate_rotation(self._start.rotation, self._end.rotation, fraction))


@dataclasses.dataclass
class StreamStats:
    sent: int = 0
    send_errors: int = 0
    last_error: str = ''
    max_gap_s: float = 0.0


class ServoStreamer:
    """Samples a :class:`PoseInterpolator` at ``rate_hz`` on a thread and sends each setpoint.

    :param send: called with each setpoint (base frame, metres); raising counts a send error.
    :param interpolator: the ramp to sample (shared with the backend, guarded by :attr:`lock`).
    :param rate_hz: streaming rate, >= 100 Hz for the xArm's servo mode.
    :param clock: monotonic seconds.
    """

    def __init__(self, send: Callable[[Pose], None], interpolator: PoseInterpolator, rate_hz: float,
                 clock: Callable[[], float] = time.monotonic, limit: StreamLimit | None = None) -> None:
        if rate_hz < 100:
            raise ValueError(f'servo streaming needs >= 100 Hz, got {rate_hz!r} Hz')
        self._send = send
        self.interpolator = interpolator
        self.period_s = 1.0 / float(rate_hz)
        self._clock = clock
        self.lock = threading.Lock()
        self.stats = StreamStats()
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_send: float | None = None
        self.limit = limit
        #: the last setpoint sent (what the arm was told), under :attr:`lock`
        self.last_pose: Pose | None = None
        self._failing = FailureStreak(_LOG, 'servo setpoint')

    def step(self, now_s: float | None = None) -> Pose | None:
        """Send one setpoint (what the thread does every period); returns it, or None if paused."""
        if self._paused.is_set():
            return None
        now = self._clock() if now_s is None else now_s
        with self.lock:
            if not self.interpolator.ready:
                return None
            pose = self.interpolator.setpoint(now)
            if self.last_pose is not None:  # a send that blocked left the ramp ahead: no lunge to it
                pose = limited(self.last_pose, pose, self.period_s, self.limit)
        try:
            self._send(pose)
        except BackendError as exc:
            self.stats.send_errors += 1
            self.stats.last_error = str(exc)
            self._failing.failed(now, f'{exc} ({self.stats.send_errors} so far)', kind=str(exc))
            return None
        self._failing.succeeded(now)
        if self._last_send is not None:
            self.stats.max_gap_s = max(self.stats.max_gap_s, now - self._last_send)
        self._last_send = now
        with self.lock:
            self.last_pose = pose
        self.stats.sent += 1
        return pose

    def hold(self, now_s: float) -> None:
        """Stand still where the arm was last sent (not where the ramp got to: ahead of it after a stall)."""
        with self.lock:
            if self.last_pose is not None and self.interpolator.ready:
                self.interpolator.reset(self.last_pose, now_s)
            else:
                self.interpolator.hold(now_s)

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='vt-servo-stream', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        deadline = self._clock()
        while not self._stop.is_set():
            self.step()
            deadline += self.period_s
            delay = deadline - self._clock()
            if delay < -self.period_s:  # fell behind (GC, scheduling): restart the grid, do not burst
                deadline = self._clock()
                delay = 0.0
            if delay > 0:
                self._stop.wait(delay)

    def pause(self) -> None:
        """Stop sending (e-stop) without ending the thread."""
        self._paused.set()

    def resume(self) -> None:
        self._paused.clear()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._failing.close()


def pose_to_mm_aa(pose: Pose) -> list[float]:
    """The SDK's axis-angle pose: [x, y, z] millimetres, [rx, ry, rz] radians (base frame)."""
    return [float(v) for v in np.concatenate([pose.position * 1000.0, pose.rotvec])]


def mm_aa_to_pose(values: list[float]) -> Pose:
    """Inverse of :func:`pose_to_mm_aa`."""
    v = np.asarray(values[:6], dtype=np.float64)
    return Pose.from_xyz_rotvec(v[:3] / 1000.0, v[3:6])
