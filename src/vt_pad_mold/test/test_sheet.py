"""The casting sheet against a hand computation of the paper's 3x3 pad, and its price-table refusals."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError
from vt_pad_mold.config import load_pad
from vt_pad_mold.pipeline import BuildResult
from vt_pad_mold.sheet import casting_sheet, load_prices, to_markdown


def rounded_area(w: float, h: float, r: float) -> float:
    return w * h - (4 - math.pi) * r * r


def hand_volumes_3x3() -> dict[str, float]:
    """30.6 mm square, r 2, 4 mm thick; first pour 3 mm with a 1 deg draft; 9 cavities 1 mm deep (mm^3)."""
    w, r, t1 = 30.6, 2.0, 3.0
    d = t1 * math.tan(math.radians(1.0))  # per-side narrowing at the interface
    # prismatoid (exact: the section area is quadratic in height)
    slab = t1 / 6 * (rounded_area(w, w, r) + 4 * rounded_area(w - d, w - d, r - d / 2)
                     + rounded_area(w - 2 * d, w - 2 * d, r - d))
    r_tip, r_mouth = 1.05, 1.05 + math.tan(math.radians(1.0))
    cavity = math.pi * 1.0 / 3 * (r_tip**2 + r_tip * r_mouth + r_mouth**2)
    first = slab - 9 * cavity
    magnets = 9 * math.pi * 1.0**2 * 1.0
    pad = rounded_area(w, w, r) * 4.0
    # Mold 2: 42.6 mm block (corner r 1) 5 mm high, minus the 3 mm pocket, minus four 1.8 mm holes
    mold_2 = rounded_area(42.6, 42.6, 1.0) * 5.0 - rounded_area(w, w, r) * 3.0 - 4 * math.pi * 0.9**2 * 5.0
    return {'first_pour': first, 'second_pour': pad - first - magnets, 'magnets': magnets, 'pad': pad,
            'mold_2': mold_2}


def test_volumes_match_the_hand_computation(build_3x3: BuildResult):
    built = build_3x3.parts.volumes_mm3()
    for name, by_hand in hand_volumes_3x3().items():
        assert built[name] == pytest.approx(by_hand, rel=2e-3), name


def test_pours_and_costs_by_hand(build_3x3: BuildResult):
    sheet, hand = build_3x3.sheet, hand_volumes_3x3()
    first, second = sheet.pours
    # XP-565 at 1.07 g/cm^3; 20 % extra mixed, at least 2 g per batch; 10:1 by weight
    assert first.cast_g == pytest.approx(hand['first_pour'] / 1000 * 1.07, rel=2e-3)  # ~2.95 g
    assert first.mix_g == pytest.approx(first.cast_g * 1.2)
    assert second.cast_g == pytest.approx(hand['second_pour'] / 1000 * 1.07, rel=2e-3)  # ~1.01 g
    assert second.mix_g == 2.0  # 1.2 * 1.01 g is below the minimum batch
    for pour in sheet.pours:
        assert pour.base_g == pytest.approx(pour.mix_g * 10 / 11) and pour.activator_g == pytest.approx(pour.mix_g / 11)
    assert sheet.magnets == 9
    rows = {(r.group, r.item): r for r in sheet.rows}
    pad = 'Sensor pad (consumable)'
    assert rows[pad, 'xp565'].subtotal == pytest.approx((first.mix_g + 2.0) * 0.05)
    assert rows[pad, 'magnet_d2x1'].subtotal == pytest.approx(0.63)  # the paper's line, l. 909
    assert rows[pad, 'm2x6'].subtotal == pytest.approx(0.80)  # l. 914
    assert sheet.filament_g['mold_2'] == pytest.approx(hand['mold_2'] / 1000 * 1.24, rel=2e-3)
    fixed = 0.63 + 0.50 + 0.825 + 0.10 + 0.80  # magnets, SF 770, 406, skin, screws (paper l. 909-914)
    variable = (first.mix_g + 2.0) * 0.05 + sum(sheet.filament_g.values()) * 0.013
    assert sheet.subtotal(pad) == pytest.approx(fixed + variable)
    assert sheet.subtotal('Electronics (reusable)') == pytest.approx(41.0)  # paper: ~$41


def test_markdown_carries_the_numbers(build_3x3: BuildResult):
    text = build_3x3.sheet_path.read_text()
    assert text == to_markdown(build_3x3.sheet)
    first = build_3x3.sheet.pours[0]
    assert f'| First pour (Mold 1) | {first.volume_mm3 / 1000:.3f} | {first.cast_g:.2f} | {first.mix_g:.2f} |' in text
    assert '| Sensor pad (consumable) | magnet_d2x1 | Neodymium magnet 2 mm x 1 mm | 9.00 | each | 0.070 | 0.63 |' in text
    assert 'Layout: 3x3 grid, 9 mm pitch (xarm7_d435.yaml: sensor.layout); 9 magnets (2 mm x 1 mm).' in text


def test_price_table_refusals(tmp_path: Path, pad_dir: Path, build_3x3: BuildResult):
    spec, volumes = load_pad(pad_dir / 'pad_3x3.yaml'), build_3x3.parts.volumes_mm3()
    wrong_unit = tmp_path / 'prices.yaml'
    wrong_unit.write_text((pad_dir / 'prices.yaml').read_text().replace('unit: g, price: 0.05', 'unit: kg, price: 50'))
    with pytest.raises(ConfigError) as err:
        casting_sheet(spec, volumes, load_prices(wrong_unit))
    assert str(err.value) == "prices.yaml: items.xp565.unit: bom.elastomer needs a price per 'g', got 'kg'"
    missing = tmp_path / 'few.yaml'
    missing.write_text('items: {xp565: {description: x, unit: g, price: 0.05}}\n')
    with pytest.raises(ConfigError, match=r'few.yaml: items.magnet_d2x1: missing \(asked for by bom.magnet\)'):
        casting_sheet(spec, volumes, load_prices(missing))
    comma = tmp_path / 'comma.yaml'
    comma.write_text('items: {pcb: {description: PCB, 3x3, unit: each, price: 20}}\n')  # unquoted comma
    with pytest.raises(ConfigError, match="comma.yaml: items.pcb.3x3: unknown field"):
        load_prices(comma)
    negative = tmp_path / 'neg.yaml'
    negative.write_text('items: {xp565: {description: x, unit: g, price: -1}}\n')
    with pytest.raises(ConfigError, match='neg.yaml: items.xp565.price: expected a price >= 0'):
        load_prices(negative)
