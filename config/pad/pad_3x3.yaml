# The paper's pad: 3x3 magnets at 9 mm pitch in a 30.6 mm square, 4 mm cast body.
# Build:  vt-mold build config/pad/pad_3x3.yaml -o out/pad_3x3
#         vt-mold build config/pad/pad_3x3.yaml --rig config/rig/xarm7_d435.yaml -o out/pad_3x3
# Lengths in mm (keys end in _mm) except `layout`, which is the rig file's block, in metres; every
# field and its default: src/vt_pad_mold/README.md. "l. N" = a line of the paper's text.

layout: {rows: 3, cols: 3, pitch: 0.009}   # identical to config/rig/xarm7_d435.yaml sensor.layout

pad:
  outline_mm: [30.6, 30.6]     # issue 8: the paper's 30.6 mm active area
  corner_radius_mm: 2.0
  thickness_mm: 4.0            # l. 278: "a 4 mm cast body"

magnet:
  diameter_mm: 2.0             # l. 909, l. 982: 2 mm x 1 mm neodymium cylinders
  height_mm: 1.0
  seat_depth_mm: 1.0           # not in the paper (l. 1090 only names it); engineering default
  clearance_mm: 0.1

mold:
  wall_mm: 2.0
  floor_mm: 2.0
  draft_deg: 1.0
  headroom_mm: 2.0

spacer:
  thickness_mm: 2.0
  component_height_mm: 1.0
  margin_mm: 5.0

casting:
  density_g_cm3: 1.07          # replace with your XP-565 datasheet's value
  base_parts: 10.0             # l. 963: 10:1 by weight
  activator_parts: 1.0

bom:
  prices: prices.yaml
  pad_screws: 4                # l. 914: 4 x M2x6
  extras:                      # per-pad quantities of the paper's bill of materials (l. 911-913)
    - {item: loctite_sf770, qty: 1.0}
    - {item: loctite_406, qty: 0.5}
    - {item: anti_slip_skin, qty: 1.0}
  electronics:                 # l. 919-921
    - {item: pcb_3x3, qty: 1}
    - {item: esp32_board, qty: 1}
    - {item: ffc_10p, qty: 1}
