# A 4x4 pad at the paper's 9 mm pitch: the outline grows by one pitch (30.6 + 9 = 39.6 mm) so the
# outer cavities keep the 3x3 pad's 5.2 mm of silicone to the side. (A 4x4 grid at 9 mm in the
# 30.6 mm outline is refused: magnet 0 leaves 0.60 mm to the side, magnet.edge_margin_mm asks 1 mm.)
# Build:  vt-mold build config/pad/pad_4x4.yaml -o out/pad_4x4
# A rig file drawing this pad needs `layout: {rows: 4, cols: 4, pitch: 0.009}` in `sensor`.

layout: {rows: 4, cols: 4, pitch: 0.009}

pad:
  outline_mm: [39.6, 39.6]
  thickness_mm: 4.0

magnet:
  diameter_mm: 2.0
  height_mm: 1.0
  seat_depth_mm: 1.0

bom:
  prices: prices.yaml
  extras:
    - {item: loctite_sf770, qty: 1.5}      # bonding area ~1.7x the 3x3 pad's
    - {item: loctite_406, qty: 0.8}
    - {item: anti_slip_skin, qty: 1.7}
  electronics:
    - {item: pcb_4x4, qty: 1}
    - {item: esp32_board, qty: 1}
    - {item: ffc_10p, qty: 1}
