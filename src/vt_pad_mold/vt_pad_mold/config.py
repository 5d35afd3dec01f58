"""The pad file: every dimension of the pad, its molds and spacer, loaded once into frozen dataclasses.

Lengths are millimetres (the CAD and printing unit; keys end in ``_mm``) except the ``layout``
block, which is the rig file's, in metres. Every field has a default, so a pad file may be as
short as its ``layout``; an unknown key is refused (a typo would otherwise fall back to a
default silently). Each field documents its unit and where its default comes from; "paper l. N"
is a line of the paper's text (shared/seed/000_d060d7da9839fc9c.txt). :func:`field_table`
renders that documentation for the README.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml
from vt_pad_mold.layout import Layout, layout_from_rig, parse_layout


def spec(default: Any, unit: str, doc: str, low: float = -math.inf, high: float = math.inf) -> Any:
    """A field with its unit, meaning and allowed range (inclusive), read by :func:`_read_section`."""
    return dataclasses.field(default=default, metadata={'unit': unit, 'doc': doc, 'low': low, 'high': high})


@dataclasses.dataclass(frozen=True)
class PadGeometry:
    outline_mm: tuple[float, float] = spec((30.6, 30.6), 'mm', 'pad outline along pad x, y (issue 8: the paper\'s 30.6 mm active area)', 1.0, 500.0)
    corner_radius_mm: float = spec(2.0, 'mm', 'outline corner radius (engineering default)', 0.0, 250.0)
    thickness_mm: float = spec(4.0, 'mm', 'cast body thickness, both pours (paper l. 278: "4 mm cast body")', 0.5, 50.0)


@dataclasses.dataclass(frozen=True)
class MagnetSpec:
    diameter_mm: float = spec(2.0, 'mm', 'magnet diameter (paper l. 909, l. 982: 2 mm x 1 mm)', 0.1, 50.0)
    height_mm: float = spec(1.0, 'mm', 'magnet height (paper l. 909, l. 982)', 0.1, 50.0)
    seat_depth_mm: float = spec(1.0, 'mm', 'magnet top face below the contact surface = second-pour thickness over the magnets (the paper gives none, l. 1090 names it a source of variation; engineering default)', 0.1, 50.0)
    clearance_mm: float = spec(0.1, 'mm', 'cavity diameter at its floor minus magnet diameter (press fit in silicone)', 0.0, 5.0)
    edge_margin_mm: float = spec(1.0, 'mm', 'least silicone between a cavity and the pad\'s side', 0.0, 50.0)
    min_web_mm: float = spec(1.0, 'mm', 'least silicone between two cavities', 0.0, 50.0)
    min_floor_mm: float = spec(0.5, 'mm', 'least silicone under a cavity (keeps it blind)', 0.0, 50.0)


@dataclasses.dataclass(frozen=True)
class MoldSpec:
    wall_mm: float = spec(2.0, 'mm', 'Mold 1 side wall thickness', 0.0, 50.0)
    floor_mm: float = spec(2.0, 'mm', 'floor thickness of Mold 1 and Mold 2', 0.0, 50.0)
    flange_mm: float = spec(6.0, 'mm', 'Molds 2/3: rim beyond the pad outline that carries the clamp screws', 0.0, 100.0)
    outer_radius_mm: float = spec(1.0, 'mm', 'corner radius of the Molds 2/3 footprint', 0.0, 100.0)
    draft_deg: float = spec(1.0, 'deg', 'draft of Mold 1\'s walls and magnet pins (release of the first pour)', 0.0, 10.0)
    headroom_mm: float = spec(2.0, 'mm', 'Mold 3 wall above the fill line', 0.0, 50.0)
    fill_line_height_mm: float = spec(0.6, 'mm', 'fill-line groove height, inside Mold 3, lower edge = pad surface', 0.1, 10.0)
    fill_line_depth_mm: float = spec(0.4, 'mm', 'fill-line groove depth into Mold 3\'s wall', 0.1, 10.0)
    screw_pilot_mm: float = spec(1.8, 'mm', 'Mold 2 clamp holes (M2 self-tapping into PLA)', 0.5, 20.0)
    screw_clearance_mm: float = spec(2.4, 'mm', 'Mold 3 clamp holes (M2 clearance)', 0.5, 20.0)
    min_wall_mm: float = spec(0.8, 'mm', 'thinnest printable wall anywhere (two 0.4 mm nozzle lines)', 0.1, 10.0)
    segments: int = spec(64, '-', 'polygon segments per full circle', 12, 1024)


@dataclasses.dataclass(frozen=True)
class SpacerSpec:
    margin_mm: float = spec(5.0, 'mm', 'spacer beyond the pad outline on each side (room for the screws)', 0.0, 100.0)
    corner_radius_mm: float = spec(2.0, 'mm', 'spacer outline corner radius', 0.0, 100.0)
    thickness_mm: float = spec(2.0, 'mm', 'spacer thickness = pad offset above the PCB', 0.2, 50.0)
    skin_mm: float = spec(0.6, 'mm', 'PLA over the component pocket, the pad\'s bonding face (0: open window)', 0.0, 10.0)
    component_height_mm: float = spec(1.0, 'mm', 'tallest surface-mount part under the pad (engineering default)', 0.0, 20.0)
    component_clearance_mm: float = spec(0.3, 'mm', 'air above the tallest part', 0.0, 10.0)
    keepout_margin_mm: float = spec(3.0, 'mm', 'component pocket beyond the outermost magnet centres', 0.0, 100.0)
    screw_hole_mm: float = spec(2.2, 'mm', 'screw holes (M2 clearance; paper l. 914, l. 1007: M2 machine screws)', 0.5, 20.0)
    screw_inset_mm: float = spec(2.5, 'mm', 'screw hole centre from the spacer edge', 0.0, 100.0)
    screw_head_mm: float = spec(3.8, 'mm', 'screw head diameter, must clear the pad outline (M2 socket head)', 0.5, 20.0)


@dataclasses.dataclass(frozen=True)
class CastingSpec:
    density_g_cm3: float = spec(1.07, 'g/cm^3', 'cured XP-565 density (no datasheet value at hand: typical soft platinum silicone, e.g. Ecoflex 00-30 at 1.07; replace with your datasheet\'s)', 0.5, 3.0)
    base_parts: float = spec(10.0, 'parts', 'base, by weight (paper l. 963: 10:1 base-to-activator)', 0.01, 1000.0)
    activator_parts: float = spec(1.0, 'parts', 'activator, by weight (paper l. 963)', 0.01, 1000.0)
    excess_fraction: float = spec(0.2, '-', 'mixed beyond the cast mass (cup and stick losses)', 0.0, 10.0)
    min_batch_g: float = spec(2.0, 'g', 'smallest batch weighed reliably at 10:1 on a 0.01 g scale', 0.0, 1000.0)
    pla_density_g_cm3: float = spec(1.24, 'g/cm^3', 'PLA density', 0.5, 3.0)
    print_fill: float = spec(1.0, '-', 'printed fraction of each part\'s volume (1: solid)', 0.01, 1.0)
    degas_min: float = spec(20.0, 'min', 'vacuum degassing per batch (paper l. 965-966)', 0.0, 1000.0)
    partial_cure_h: float = spec(6.5, 'h', 'first pour before the second (~40 % cure; paper l. 967-969)', 0.0, 1000.0)
    full_cure_h: float = spec(16.0, 'h', 'second pour full cure (paper l. 969, l. 989)', 0.0, 1000.0)


@dataclasses.dataclass(frozen=True)
class BomLine:
    """A fixed quantity of a price-table item per pad (adhesives, skin, electronics)."""

    item: str
    qty: float


@dataclasses.dataclass(frozen=True)
class BomSpec:
    prices: str = spec('prices.yaml', '-', 'price table, relative to the pad file')
    elastomer: str = spec('xp565', '-', 'price item of the elastomer (unit g)')
    magnet: str = spec('magnet_d2x1', '-', 'price item of one magnet (unit each)')
    filament: str = spec('pla', '-', 'price item of the filament (unit g)')
    screw: str = spec('m2x6', '-', 'price item of one screw (unit each; paper l. 914: M2x6)')
    pad_screws: int = spec(4, '-', 'screws per pad (paper l. 914: 4)', 0, 100)
    mold_screws: int = spec(4, '-', 'clamp screws for Molds 2/3 (tooling, reused)', 0, 100)
    extras: tuple[BomLine, ...] = dataclasses.field(default=(), metadata={'unit': '-', 'doc': 'fixed per-pad consumables: [{item, qty}] in the item\'s unit'})
    electronics: tuple[BomLine, ...] = dataclasses.field(default=(), metadata={'unit': '-', 'doc': 'reusable electronics: [{item, qty}]'})


SECTIONS: dict[str, type] = {
    'pad': PadGeometry, 'magnet': MagnetSpec, 'mold': MoldSpec, 'spacer': SpacerSpec,
    'casting': CastingSpec, 'bom': BomSpec,
}


@dataclasses.dataclass(frozen=True)
class PadSpec:
    """One pad file, checked for types and ranges (fit is :func:`vt_pad_mold.checks.check_fit`'s job)."""

    source: str
    #: directory the pad file's relative paths (``bom.prices``) start from.
    base_dir: Path
    pad: PadGeometry
    magnet: MagnetSpec
    mold: MoldSpec
    spacer: SpacerSpec
    casting: CastingSpec
    bom: BomSpec
    layout: Layout

    @property
    def first_pour_mm(self) -> float:
        """Thickness of the first pour (the base layer with the magnet cavities)."""
        return self.pad.thickness_mm - self.magnet.seat_depth_mm

    @property
    def cavity_floor_radius_mm(self) -> float:
        """Radius of a magnet cavity at its floor (the pin tip of Mold 1)."""
        return (self.magnet.diameter_mm + self.magnet.clearance_mm) / 2

    @property
    def cavity_mouth_radius_mm(self) -> float:
        """Radius of a magnet cavity at its mouth (the pin root): the floor radius plus the draft."""
        return self.cavity_floor_radius_mm + self.magnet.height_mm * math.tan(math.radians(self.mold.draft_deg))

    @property
    def draft_offset_mm(self) -> float:
        """How much narrower, per side, the first pour's interface face is than its bottom face."""
        return self.first_pour_mm * math.tan(math.radians(self.mold.draft_deg))

    @property
    def prices_path(self) -> Path:
        return (self.base_dir / self.bom.prices).resolve()


def _value(source: str, field: str, raw: Any, default: Any, meta: dict[str, Any]) -> Any:
    low, high = meta.get('low', -math.inf), meta.get('high', math.inf)
    if isinstance(default, str):
        if not isinstance(raw, str) or not raw:
            raise ConfigError(source, field, f'expected a non-empty string, got {raw!r}')
        return raw
    if isinstance(default, tuple):
        if (not isinstance(raw, (list, tuple)) or len(raw) != len(default)
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)):
            raise ConfigError(source, field, f'expected a list of {len(default)} numbers, got {raw!r}')
        for v in raw:
            _value(source, field, v, 0.0, meta)
        return tuple(float(v) for v in raw)
    if isinstance(default, int):
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ConfigError(source, field, f'expected an integer, got {raw!r}')
    elif isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        raise ConfigError(source, field, f'expected a finite number, got {raw!r}')
    if not low <= raw <= high:
        raise ConfigError(source, field, f'{raw!r} is outside [{low:g}, {high:g}]')
    return raw if isinstance(default, int) else float(raw)


def _bom_lines(source: str, field: str, raw: Any) -> tuple[BomLine, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ConfigError(source, field, f'expected a list of {{item, qty}}, got {raw!r}')
    lines = []
    for i, entry in enumerate(raw):
        where = f'{field}[{i}]'
        if not isinstance(entry, dict) or set(entry) != {'item', 'qty'}:
            raise ConfigError(source, where, f'expected {{item: NAME, qty: NUMBER}}, got {entry!r}')
        item = _value(source, f'{where}.item', entry['item'], '', {})
        qty = _value(source, f'{where}.qty', entry['qty'], 0.0, {'low': 0.0})
        lines.append(BomLine(item, qty))
    return tuple(lines)


def _read_section(source: str, name: str, cls: type, raw: Any) -> Any:
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(source, name, f'expected a mapping, got {raw!r}')
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - set(fields))
    if unknown:
        raise ConfigError(source, f'{name}.{unknown[0]}', f'unknown field (known: {", ".join(fields)})')
    values = {}
    for key, value in raw.items():
        field = fields[key]
        if key in ('extras', 'electronics'):
            values[key] = _bom_lines(source, f'{name}.{key}', value)
        else:
            values[key] = _value(source, f'{name}.{key}', value, field.default, dict(field.metadata))
    return cls(**values)


def parse_pad(data: Any, source: str, base_dir: Path, rig_layout: Layout | None = None) -> PadSpec:
    """Build a :class:`PadSpec` from parsed YAML.

    :param source: file name for error messages.
    :param base_dir: directory relative paths start from.
    :param rig_layout: the rig's ``sensor.layout`` (``--rig``); a ``layout`` block in the pad file
        must then agree with it.
    :raises ConfigError: naming the file and field of any bad or missing value.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(source, '(top level)', f'expected a mapping, got {data!r}')
    unknown = sorted(set(data) - set(SECTIONS) - {'layout'})
    if unknown:
        raise ConfigError(source, unknown[0], f'unknown section (known: layout, {", ".join(SECTIONS)})')
    sections = {name: _read_section(source, name, cls, data.get(name)) for name, cls in SECTIONS.items()}
    layout = parse_layout(data['layout'], source, 'layout') if data.get('layout') is not None else None
    if rig_layout is not None:
        if layout is not None and not layout.same_as(rig_layout):
            raise ConfigError(source, 'layout', f'{layout.describe()} disagrees with {rig_layout.source}: '
                              f'{rig_layout.field} ({rig_layout.describe()}); remove the block or pass the matching rig')
        layout = rig_layout
    if layout is None:
        raise ConfigError(source, 'layout', "missing: copy the rig file's sensor.layout block here or pass --rig")
    return PadSpec(source=source, base_dir=base_dir, layout=layout, **sections)


def load_pad(path: str | Path, rig: str | Path | None = None) -> PadSpec:
    """Read a pad file (and, with ``rig``, take the magnet grid from that rig's ``sensor.layout``).

    :raises ConfigError: unreadable file, bad YAML, or any bad value, naming file and field.
    """
    source = Path(path)
    data = load_yaml(source, 'pad file')
    rig_layout = layout_from_rig(rig) if rig is not None else None
    return parse_pad(data, source.name, source.resolve().parent, rig_layout)


def field_table() -> str:
    """Markdown table of every pad-file field: default, unit, meaning (the README embeds it verbatim)."""
    lines = ['| field | default | unit | meaning |', '|---|---|---|---|',
             "| `layout` | (required) | m | the rig file's `sensor.layout`: `{rows, cols, pitch}` or "
             '`{positions: [[x, y, z], ...]}` (or `--rig RIG`) |']
    for name, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            default = f.default
            shown = '[]' if default == () else (list(default) if isinstance(default, tuple) else default)
            lines.append(f'| `{name}.{f.name}` | `{shown}` | {f.metadata["unit"]} | {f.metadata["doc"]} |')
    return '\n'.join(lines) + '\n'
