"""Offscreen rendering of the rig's cameras: one ``mujoco.Renderer`` per camera, reused every frame.

Shadows, reflections and the skybox are off (on 2 cores without a GPU a shadow map costs more than
the rest of the frame); the image size and pinhole intrinsics are the rig file's, so a rendered
pixel is where :mod:`vt_overlay` projects the same 3-D point (tested).

Example::

    cameras = CameraRenderer(sim)
    rgb = cameras.render('external')     # (480, 640, 3) uint8, RGB
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import mujoco
import numpy as np

from vt_sim.errors import SimRenderError
from vt_sim.model import SimRig

#: what to install when no GL library can be loaded (the message names it)
GL_PACKAGES = ('Debian/Ubuntu: sudo apt-get install libegl1 libegl-mesa0 (MUJOCO_GL=egl), '
               'or libosmesa6 (MUJOCO_GL=osmesa)')


def _gl_errors() -> tuple[type[BaseException], ...]:
    """What ``mujoco.Renderer`` raises when no offscreen context can be made.

    Besides mujoco's own errors: ``ImportError`` when the EGL or OSMesa library is missing, and
    PyOpenGL's errors (``NullFunctionError``) when the library is there but lacks the entry point
    the backend calls (an OSMesa without ``OSMesaCreateContextExt``).
    """
    errors: tuple[type[BaseException], ...] = (mujoco.FatalError, RuntimeError, ValueError, ImportError)
    try:
        from OpenGL.error import Error  # PyOpenGL: mujoco's own dependency for its EGL/OSMesa backends
    except ImportError:
        return errors
    return (*errors, Error)


class CameraRenderer:
    """Renders the rig cameras of ``sim`` at their rig-file resolutions.

    :param sim: the simulated rig (its model, data and rig cameras).
    :param cameras: names to render (default: every rig camera).
    :raises SimRenderError: when no offscreen OpenGL context can be made (names ``MUJOCO_GL``).
    """

    def __init__(self, sim: SimRig, cameras: Sequence[str] | None = None) -> None:
        self.sim = sim
        names = list(cameras) if cameras is not None else [c.name for c in sim.rig.cameras]
        self._renderers: dict[str, mujoco.Renderer] = {}
        self._buffers: dict[str, np.ndarray] = {}
        self.option = mujoco.MjvOption()
        for name in names:
            config = sim.rig.camera(name)
            if config.intrinsics is None:
                raise SimRenderError(f'camera {name!r} has no intrinsics in {sim.rig.source.name}')
            width, height = config.intrinsics.width, config.intrinsics.height
            try:
                renderer = mujoco.Renderer(sim.model, height=height, width=width)
            except _gl_errors() as exc:
                self.close()
                gl = os.environ.get('MUJOCO_GL', '(unset)')
                raise SimRenderError(
                    f'cannot render camera {name!r} offscreen with MUJOCO_GL={gl}: {type(exc).__name__}: {exc}. '
                    f'Set MUJOCO_GL=egl (or osmesa) before mujoco is first imported, with its library installed '
                    f'({GL_PACKAGES}).') from None
            flags = renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
            self._renderers[name] = renderer
            self._buffers[name] = np.empty((height, width, 3), dtype=np.uint8)

    @property
    def names(self) -> list[str]:
        return list(self._renderers)

    def render(self, name: str, copy: bool = True) -> np.ndarray:
        """RGB image ``(height, width, 3)`` uint8 of camera ``name`` at the current sim state.

        :param copy: return a new array (safe to publish); ``False`` returns the reused buffer,
            overwritten by the next call.
        """
        renderer = self._renderers.get(name)
        if renderer is None:
            raise SimRenderError(f'no camera {name!r} to render; have {", ".join(self._renderers)}')
        renderer.update_scene(self.sim.data, camera=name, scene_option=self.option)
        # update_scene rebuilds the scene but keeps our flags; render into the reused buffer.
        out = renderer.render(out=self._buffers[name])
        return out.copy() if copy else out

    def close(self) -> None:
        """Free the OpenGL contexts (also done when garbage-collected)."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
