"""The bridge's deliberate errors, all under :class:`vt_msgs_py.errors.VtError`.

Each message carries the offending value (a server's error text, an observation's age, a
backend's API code), so a log line alone says what went wrong and where.
"""

from __future__ import annotations

from vt_msgs_py.errors import VtError


class PolicyServerError(VtError):
    """The policy server failed: it sent an error text frame, a malformed reply, or went away."""


class PolicyConnectionError(PolicyServerError):
    """No connection to the policy server (refused, handshake failed, closed, or backing off)."""


class PolicyTimeoutError(PolicyServerError):
    """The server did not answer within the timeout; the connection is dropped, never reused."""


class ProtocolError(PolicyServerError):
    """A frame that does not decode as openpi's msgpack-numpy; the message names field and offset."""


class StaleObservationError(VtError):
    """An observation input is missing or older than its limit; the arm holds.

    :param source: what is stale, e.g. ``'joint_states'`` or an image topic.
    :param age_ms: its age in milliseconds (``None``: never received; negative: stamped in the future).
    :param limit_ms: the allowed age in milliseconds.
    """

    def __init__(self, source: str, age_ms: float | None, limit_ms: float) -> None:
        self.source = source
        self.age_ms = age_ms
        self.limit_ms = limit_ms
        if age_ms is None:
            text = f'{source} never received, limit {limit_ms:.0f} ms'
        elif age_ms < 0:
            text = (f'{source} stamped {-age_ms:.0f} ms in the future (the clock was stepped back, or the '
                    f'clocks are not in sync), limit {limit_ms:.0f} ms')
        else:
            text = f'{source} {age_ms:.0f} ms old, limit {limit_ms:.0f} ms'
        super().__init__(text)


class BackendError(VtError):
    """A robot backend failed: not connected, an SDK call returned an error code, a service failed."""


class NotConnectedError(BackendError):
    """A backend method that needs a connection was called before ``connect()``."""
