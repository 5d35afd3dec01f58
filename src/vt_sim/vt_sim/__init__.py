"""The simulated Visible Touch rig in MuJoCo: xArm7, gripper, tactile pads, cameras and an object, the embedded default of the demo.

MuJoCo picks its OpenGL platform when ``mujoco`` is first imported, so the headless default
(``MUJOCO_GL=egl``) is set here, before any module of this package imports it; an explicit
``MUJOCO_GL`` in the environment wins.
"""

import os
import sys

if sys.platform.startswith('linux'):
    os.environ.setdefault('MUJOCO_GL', 'egl')
