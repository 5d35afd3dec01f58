"""The casting sheet: what to mix for each pour, how many magnets, and what one pad costs.

Volumes come from the built solids (so a change of outline, draft or layout is priced as
built); everything else is arithmetic on the pad file's ``casting`` and ``bom`` sections and a
price table (``prices.yaml``: ``currency`` and ``items: {key: {description, unit, price}}``).
Mixed mass per pour is ``max(cast mass * (1 + excess_fraction), min_batch_g)``, split by weight
``base_parts : activator_parts`` (paper l. 963: 10:1); the elastomer is priced on what is mixed.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml
from vt_pad_mold.config import PadSpec


@dataclasses.dataclass(frozen=True)
class PriceItem:
    description: str
    unit: str
    price: float


@dataclasses.dataclass(frozen=True)
class PriceTable:
    source: str
    currency: str
    items: dict[str, PriceItem]

    def get(self, key: str, unit: str | None, used_by: str) -> PriceItem:
        """The item ``key``; ConfigError naming the price file (or the pad field that asked) if absent or in the wrong unit."""
        item = self.items.get(key)
        if item is None:
            raise ConfigError(self.source, f'items.{key}', f'missing (asked for by {used_by}); '
                              f'known: {", ".join(sorted(self.items))}')
        if unit is not None and item.unit != unit:
            raise ConfigError(self.source, f'items.{key}.unit', f'{used_by} needs a price per {unit!r}, '
                              f'got {item.unit!r}')
        return item


def load_prices(path: str | Path) -> PriceTable:
    """Read a price table.

    :raises ConfigError: unreadable file or a bad item, naming the file and ``items.KEY.field``.
    """
    path = Path(path)
    data = load_yaml(path, 'price table')
    name = path.name
    if not isinstance(data, dict) or not isinstance(data.get('items'), dict):
        raise ConfigError(name, 'items', 'expected a mapping of item -> {description, unit, price}')
    currency = data.get('currency', 'USD')
    if not isinstance(currency, str) or not currency:
        raise ConfigError(name, 'currency', f'expected a currency code, got {currency!r}')
    items = {}
    for key, raw in data['items'].items():
        if not isinstance(raw, dict):
            raise ConfigError(name, f'items.{key}', f'expected {{description, unit, price}}, got {raw!r}')
        unknown = sorted(set(raw) - {'description', 'unit', 'price'}, key=str)
        if unknown:
            raise ConfigError(name, f'items.{key}.{unknown[0]}', 'unknown field (known: description, unit, price; '
                              'quote a description that contains a comma)')
        for field in ('description', 'unit'):
            if not isinstance(raw.get(field), str) or not raw[field]:
                raise ConfigError(name, f'items.{key}.{field}', f'expected a non-empty string, got {raw.get(field)!r}')
        price = raw.get('price')
        if isinstance(price, bool) or not isinstance(price, (int, float)) or not math.isfinite(price) or price < 0:
            raise ConfigError(name, f'items.{key}.price', f'expected a price >= 0, got {price!r}')
        items[str(key)] = PriceItem(raw['description'], raw['unit'], float(price))
    return PriceTable(name, currency, items)


@dataclasses.dataclass(frozen=True)
class Pour:
    name: str
    volume_mm3: float
    #: elastomer that ends up in the pad, g.
    cast_g: float
    #: what to mix (cast mass plus losses, at least one minimum batch), g.
    mix_g: float
    base_g: float
    activator_g: float


@dataclasses.dataclass(frozen=True)
class BomRow:
    group: str
    item: str
    description: str
    qty: float
    unit: str
    unit_price: float

    @property
    def subtotal(self) -> float:
        return self.qty * self.unit_price


@dataclasses.dataclass(frozen=True)
class CastingSheet:
    pad_file: str
    layout: str
    currency: str
    pours: tuple[Pour, ...]
    magnets: int
    magnet_size: str
    #: printed part -> filament mass, g.
    filament_g: dict[str, float]
    rows: tuple[BomRow, ...]
    notes: tuple[str, ...]

    def subtotal(self, group: str) -> float:
        return sum(r.subtotal for r in self.rows if r.group == group)

    @property
    def groups(self) -> list[str]:
        return list(dict.fromkeys(r.group for r in self.rows))


PAD_GROUP, TOOLING_GROUP, ELECTRONICS_GROUP = 'Sensor pad (consumable)', 'Tooling (reused)', 'Electronics (reusable)'


def _pour(spec: PadSpec, name: str, volume_mm3: float) -> Pour:
    c = spec.casting
    cast = volume_mm3 / 1000.0 * c.density_g_cm3
    mix = max(cast * (1.0 + c.excess_fraction), c.min_batch_g)
    parts = c.base_parts + c.activator_parts
    return Pour(name, volume_mm3, cast, mix, mix * c.base_parts / parts, mix * c.activator_parts / parts)


def casting_sheet(spec: PadSpec, volumes_mm3: dict[str, float], prices: PriceTable) -> CastingSheet:
    """Compute the sheet from part volumes (``first_pour``, ``second_pour`` and each printed part, mm^3).

    :raises ConfigError: a price item the pad file names is missing or has the wrong unit.
    """
    c, b = spec.casting, spec.bom
    pours = (_pour(spec, 'First pour (Mold 1)', volumes_mm3['first_pour']),
             _pour(spec, 'Second pour (Molds 2 + 3)', volumes_mm3['second_pour']))
    filament = {n: volumes_mm3[n] / 1000.0 * c.pla_density_g_cm3 * c.print_fill
                for n in ('mold_1', 'mold_2', 'mold_3', 'spacer')}
    n = spec.layout.count
    rows = []

    def add(group: str, key: str, qty: float, unit: str | None, used_by: str) -> None:
        item = prices.get(key, unit, used_by)
        rows.append(BomRow(group, key, item.description, qty, item.unit, item.price))

    add(PAD_GROUP, b.elastomer, sum(p.mix_g for p in pours), 'g', 'bom.elastomer')
    add(PAD_GROUP, b.magnet, float(n), 'each', 'bom.magnet')
    add(PAD_GROUP, b.filament, sum(filament.values()), 'g', 'bom.filament')
    for i, line in enumerate(b.extras):
        add(PAD_GROUP, line.item, line.qty, None, f'bom.extras[{i}]')
    if b.pad_screws:
        add(PAD_GROUP, b.screw, float(b.pad_screws), 'each', 'bom.screw')
    if b.mold_screws:
        add(TOOLING_GROUP, b.screw, float(b.mold_screws), 'each', 'bom.mold_screws')
    for i, line in enumerate(b.electronics):
        add(ELECTRONICS_GROUP, line.item, line.qty, None, f'bom.electronics[{i}]')
    notes = (
        f'Mix each batch {c.base_parts:g}:{c.activator_parts:g} base:activator by weight, degas '
        f'{c.degas_min:g} min (paper l. 963-966).',
        f'First pour: fill Mold 1 to the rim, scrape level, cure {c.partial_cure_h:g} h (~40 %, paper l. 967-969); '
        'demold and lay it cavities-up in Mold 2.',
        f'Press the {n} magnets into the cavities, screw Mold 3 onto Mold 2, pour to the lower edge of the fill '
        f'line, cure {c.full_cure_h:g} h (paper l. 980-989).',
        'Filament counts all four printed parts for every pad, as the paper\'s bill of materials does '
        '(l. 910); reused molds cost only the spacer.',
    )
    size = f'{spec.magnet.diameter_mm:g} mm x {spec.magnet.height_mm:g} mm'
    return CastingSheet(spec.source, f'{spec.layout.describe()} ({spec.layout.source}: {spec.layout.field})',
                        prices.currency, pours, n, size, filament, tuple(rows), notes)


def to_markdown(sheet: CastingSheet) -> str:
    """The sheet as Markdown (printed by ``vt-mold`` and written to ``casting_sheet.md``)."""
    cur = sheet.currency
    out = [f'# Casting sheet: {sheet.pad_file}', '', f'Layout: {sheet.layout}; {sheet.magnets} magnets '
           f'({sheet.magnet_size}).', '', '## Pours', '',
           '| pour | volume (cm^3) | cast (g) | mix (g) | base (g) | activator (g) |', '|---|---:|---:|---:|---:|---:|']
    for p in sheet.pours:
        out.append(f'| {p.name} | {p.volume_mm3 / 1000:.3f} | {p.cast_g:.2f} | {p.mix_g:.2f} | {p.base_g:.2f} | '
                   f'{p.activator_g:.2f} |')
    total_cast, total_mix = sum(p.cast_g for p in sheet.pours), sum(p.mix_g for p in sheet.pours)
    out += [f'| **total** | {sum(p.volume_mm3 for p in sheet.pours) / 1000:.3f} | {total_cast:.2f} | {total_mix:.2f} | '
            f'{sum(p.base_g for p in sheet.pours):.2f} | {sum(p.activator_g for p in sheet.pours):.2f} |', '',
            '## Printed parts', '', '| part | filament (g) |', '|---|---:|']
    out += [f'| {name} | {grams:.2f} |' for name, grams in sheet.filament_g.items()]
    out += [f'| **total** | {sum(sheet.filament_g.values()):.2f} |', '', '## Bill of materials', '',
            f'| group | item | description | qty | unit | unit price ({cur}) | subtotal ({cur}) |',
            '|---|---|---|---:|---|---:|---:|']
    for r in sheet.rows:
        out.append(f'| {r.group} | {r.item} | {r.description} | {r.qty:.2f} | {r.unit} | {r.unit_price:.3f} | '
                   f'{r.subtotal:.2f} |')
    for group in sheet.groups:
        out.append(f'| **{group} subtotal** | | | | | | **{sheet.subtotal(group):.2f}** |')
    out += ['', '## Procedure', ''] + [f'{i + 1}. {note}' for i, note in enumerate(sheet.notes)]
    return '\n'.join(out) + '\n'


def sheet_summary(sheet: CastingSheet) -> dict[str, Any]:
    """Key numbers as plain values (for logs and the manifest)."""
    return {'mix_g': [round(p.mix_g, 3) for p in sheet.pours], 'magnets': sheet.magnets,
            'filament_g': round(sum(sheet.filament_g.values()), 3),
            'subtotals': {g: round(sheet.subtotal(g), 3) for g in sheet.groups}}
