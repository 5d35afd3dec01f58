"""vt_dataset: demonstrations in, fine-tuning datasets out (Section 4.2 and Appendix F of the paper).

Raw streams are recorded once (:mod:`vt_dataset.recorder`); every input variant is rendered post
hoc (:mod:`vt_dataset.export`) so that all conditions train on the same data; episodes are
filtered by the paper's acceptance criterion (:mod:`vt_dataset.acceptance`) and summarised per
task (:mod:`vt_dataset.taskstats`, :mod:`vt_dataset.correlation`).
"""
