"""Pad file in, print-ready folder out: the steps ``vt-mold build`` runs, callable from Python.

Order matters for failing early and cheaply: the pad file and the fit checks run before the CAD
kernel is imported, the price table is read before any file is written, and the preview is
drawn last (the STLs and their self-check are what a user needs first).
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from tqdm import tqdm

from vt_pad_mold.checks import check_fit
from vt_pad_mold.config import PadSpec, load_pad
from vt_pad_mold.errors import OutputError
from vt_pad_mold.export import ExportResult, write_parts
from vt_pad_mold.parts import PadParts, build_parts
from vt_pad_mold.sheet import CastingSheet, casting_sheet, load_prices, to_markdown

_LOG = logging.getLogger('vt.pad_mold')


@dataclasses.dataclass(frozen=True)
class BuildResult:
    spec: PadSpec
    parts: PadParts
    export: ExportResult
    sheet: CastingSheet
    sheet_path: Path
    preview_path: Path | None


def sheet_for(spec: PadSpec, parts: PadParts, prices: str | Path | None = None) -> CastingSheet:
    """The casting sheet of built parts, priced from ``prices`` (default: the pad file's ``bom.prices``)."""
    table = load_prices(prices if prices is not None else spec.prices_path)
    return casting_sheet(spec, parts.volumes_mm3(), table)


def build_pad(pad: str | Path, out_dir: str | Path, rig: str | Path | None = None, prices: str | Path | None = None,
              preview: bool = True, progress: bool = False) -> BuildResult:
    """Load, check, build, write STLs + manifest + casting sheet (+ preview PNG) into ``out_dir``.

    :param rig: take the magnet grid from this rig file's ``sensor.layout``.
    :param prices: price table; default the pad file's ``bom.prices``.
    :raises ConfigError: bad pad/rig/price file, or a layout that does not fit (named constraint).
    :raises CadUnavailableError: the optional 'cad' extra is missing.
    :raises GeometryError: a part failed its mesh or cavity-position self-check.
    """
    steps = ['check', 'solids', 'stl', 'sheet'] + (['preview'] if preview else [])
    bar = tqdm(steps, desc='vt-mold build', unit='step', disable=not progress, leave=False)
    spec = load_pad(pad, rig)
    check_fit(spec)
    table = load_prices(prices if prices is not None else spec.prices_path)
    _LOG.info('%s: %s from %s: %s', spec.source, spec.layout.describe(), spec.layout.source, spec.layout.field)
    bar.update()
    parts = build_parts(spec)
    bar.update()
    export = write_parts(parts, out_dir)
    _LOG.info('wrote %d STL files; pins measured in mold_1.stl are at most %.2g mm off the layout',
              len(export.files), export.cavity_error_mm)
    bar.update()
    sheet = casting_sheet(spec, parts.volumes_mm3(), table)
    sheet_path = Path(out_dir) / 'casting_sheet.md'
    try:
        sheet_path.write_text(to_markdown(sheet))
    except OSError as exc:
        raise OutputError(f'{sheet_path}: cannot write the casting sheet: {exc.strerror}') from None
    bar.update()
    preview_path = None
    if preview:
        from vt_pad_mold.preview import write_preview  # OpenCV drawing, only when asked for

        preview_path = write_preview(parts, Path(out_dir) / 'preview.png')
        bar.update()
    bar.close()
    return BuildResult(spec, parts, export, sheet, sheet_path, preview_path)
