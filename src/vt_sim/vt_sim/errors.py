"""The simulator's deliberate errors, all under :class:`vt_msgs_py.errors.VtError`."""

from __future__ import annotations

from vt_msgs_py.errors import VtError


class SimModelError(VtError):
    """The rig cannot be turned into a MuJoCo model: a URDF fact or rig value the sim cannot use.

    The message names the file and the element (joint, link, pad, camera) at fault.
    """


class SimRenderError(VtError):
    """Offscreen rendering is unavailable (no EGL/OSMesa context) or a camera does not exist."""
