"""Parametric CAD-to-mold pipeline for the magnetic tactile pad (paper Section 3.2, Appendix B).

From a pad file (outline, thickness, magnet, mold and spacer dimensions) and the rig file's
``sensor.layout`` it builds the three casting molds, the PCB spacer, a preview and a casting
sheet. Loading and checking a pad file needs only numpy and PyYAML; building geometry needs the
optional ``cad`` extra (manifold3d + trimesh).
"""
