"""vt_dataset: demonstrations in, fine-tuning datasets out (Section 4.2 and Appendix F of the paper).

Raw streams are recorded once (:mod:`vt_dataset.session` runs a vt_runtime graph,
:mod:`vt_dataset.recorder` writes one rosbag2 folder per episode); every input variant is rendered
post hoc (:mod:`vt_dataset.export`, drawing exactly as ``vt-overlay replay`` through
:mod:`vt_dataset.overlay_replay`) so that all conditions train on the same data; episodes are
filtered by the paper's acceptance criterion (:mod:`vt_dataset.acceptance`) and summarised per
task (:mod:`vt_dataset.taskstats`, :mod:`vt_dataset.correlation`).
"""
