"""LeRobot dataset format v2.1, as the LeRobot revision pinned by openpi (0cf8648) reads it.

Written with pyarrow and imageio-ffmpeg only (no ``lerobot``, ``datasets`` or torch here); the
layout rules the loader relies on are checked by :mod:`vt_dataset.lerobot.validate`.
"""
