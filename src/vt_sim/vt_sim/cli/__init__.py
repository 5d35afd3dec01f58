"""``vt-sim VERB ...``: the simulator's tools, one module per verb.

Verbs::

    vt-sim demo                                   # the closed-loop demo (= make demo)
    vt-sim snapshot -o out/sim_views              # PNGs of every rig camera at the start pose
    vt-sim make-scale -o src/vt_sim/vt_sim/data/sim_scale.yaml
    vt-sim export-mjcf -o out/vt_sim.xml          # the generated MuJoCo model

``vt-sim VERB --help`` explains every flag of a verb.
"""

from __future__ import annotations

import sys

from vt_runtime.verb_cli import dispatch

#: verb -> (module with ``main(argv) -> int``, one-line summary)
VERBS: dict[str, tuple[str, str]] = {
    'demo': ('vt_sim.demo', 'closed loop in real time: sim + driver + overlay + bridge + scripted policy'),
    'snapshot': ('vt_sim.cli.snapshot', 'render every rig camera at the start pose to PNG files'),
    'make-scale': ('vt_sim.cli.make_scale', 'scripted grasps -> per-channel scale file of the simulated pads'),
    'export-mjcf': ('vt_sim.cli.export_mjcf', 'write the MuJoCo model generated from the rig file'),
}


def emit(text: str, stream=None) -> None:
    """Write one line for the user (CLIs report on stdout; library code logs instead)."""
    (stream or sys.stdout).write(text + '\n')


def main(argv: list[str] | None = None) -> int:
    """Dispatch to the verb's ``main``; exit status 2 for an unknown or missing verb."""
    return dispatch('vt-sim', VERBS, argv)
