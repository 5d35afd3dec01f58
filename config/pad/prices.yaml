# Price table for `vt-mold build/sheet` (bom section of a pad file names the items).
# Prices: the paper's bill of materials (Appendix B, Table "Bill of materials", shared/seed
# 000_d060d7da9839fc9c.txt l. 906-922), small-quantity orders, USD. Units: what one `price` buys;
# the elastomer, magnet, filament and screw items must be per g, each, g, each.
currency: USD
items:
  xp565:          {description: 'XP-565 silicone elastomer (10:1 base/activator)', unit: g, price: 0.05}   # l. 908
  magnet_d2x1:    {description: 'Neodymium magnet 2 mm x 1 mm', unit: each, price: 0.07}                  # l. 909
  pla:            {description: 'PLA filament (molds + spacer)', unit: g, price: 0.013}                     # l. 910
  loctite_sf770:  {description: 'Loctite SF 770 primer', unit: ml, price: 0.50}                             # l. 911
  loctite_406:    {description: 'Loctite 406 cyanoacrylate', unit: ml, price: 1.65}                         # l. 912
  anti_slip_skin: {description: 'Anti-slip skin', unit: ml, price: 0.10}                                    # l. 913
  m2x6:           {description: 'M2 x 6 machine screw', unit: each, price: 0.20}                            # l. 914
  pcb_3x3:        {description: 'Magnetometer array PCB, 3x3 Allegro A31031', unit: each, price: 20.0}      # l. 919, "~$20"
  # not in the paper: a 4x4 board assumed to cost like the 3x3 one (order-quantity dominated, l. 892)
  pcb_4x4:        {description: 'Magnetometer array PCB, 4x4 Allegro A31031 (estimate)', unit: each, price: 20.0}
  esp32_board:    {description: 'ESP32-based microcontroller board', unit: each, price: 20.0}               # l. 920, "~$20"
  ffc_10p:        {description: 'Flexible flat cable 10 pin 0.5 mm, 15 mm', unit: each, price: 1.0}         # l. 921
