"""The README documents exactly the node's parameters, generated from the Params table."""

from __future__ import annotations

from pathlib import Path

from vt_overlay.overlay_node import Params
from vt_runtime.params import parameter_table

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_readme_contains_the_parameter_table() -> None:
    assert parameter_table(Params) in README.read_text()


def test_readme_picture_exists() -> None:
    assert (README.parent / 'docs' / 'variants.png').stat().st_size > 10_000
