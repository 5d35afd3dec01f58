"""The sensor driver's deliberate errors, all under :class:`vt_msgs_py.errors.VtError`.

Parsers never raise on bad bytes (they count and resynchronise, as the firmware contract
demands); these errors are for callers that hand us something unusable: an encoder given a
reading that does not fit the framing, a port that cannot be opened, a scale file that does not
describe the configured layout.
"""

from __future__ import annotations

from vt_msgs_py.errors import VtError


class FrameError(VtError):
    """A frame cannot be built (encoder side) from the given values; the message names them."""


class TransportError(VtError):
    """The byte source failed: the port cannot be opened, vanished, or a read failed.

    :param port: the port or pyserial URL, so that the message names the device.
    :param problem: what went wrong, with the underlying OS error text.
    """

    def __init__(self, port: str, problem: str) -> None:
        self.port = port
        self.problem = problem
        super().__init__(f'{port}: {problem}')


class ZeroAbortedError(VtError):
    """A ``zero`` request was abandoned before a new baseline was in force (e.g. the node shut down)."""
