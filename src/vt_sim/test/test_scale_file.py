"""The shipped sim scale is what ``vt-sim make-scale`` measures today, and the sim rig names it."""

from __future__ import annotations

import numpy as np

from vt_msgs_py.scale_file import load_scale
from vt_overlay.rig import load_rig
from vt_sim.cli.make_scale import measure_scale
from vt_sim.paths import default_rig_file, default_scale_file


def test_the_shipped_scale_is_what_make_scale_measures_now() -> None:
    """A change to the scene, the pads' response or the scripted grasp changes the scale: regenerate
    it (``vt-sim make-scale -o src/vt_sim/vt_sim/data/sim_scale.yaml``), or the demo's normalized
    readings drift from what the model gives."""
    pads, shipped = load_scale(default_scale_file())
    measured = measure_scale(episodes=3, floor=0.25)  # the file's own `source:` settings
    assert pads == ['left', 'right'] and shipped.shape == measured.shape == (2, 9, 3)
    np.testing.assert_allclose(shipped, measured, rtol=0.01)


def test_the_sim_rig_normalizes_raw_recordings_with_it() -> None:
    """vt-dataset record keeps /vt/taxels/raw only: export and replay find the scale in the rig file."""
    assert load_rig(default_rig_file()).sensor.scale_file == default_scale_file().resolve()
