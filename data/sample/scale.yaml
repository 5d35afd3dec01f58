# Per-channel scale of /vt/taxels/raw, microtesla per unit: normalized = clip(raw / scale, -1, 1).
# scale[pad][taxel][axis]: pads in `pads` order, taxel index r*cols+c, x, y, z in the axes the driver publishes (the chip axes, which the rig file `axes` entry maps to the pad frame).
pads: [left, right]
taxels_per_pad: 9
scale:
- - [92.5, 103.4, 411.8]
  - [102.3, 97.7, 439.8]
  - [109.6, 103.7, 412.0]
  - [103.8, 97.8, 370.8]
  - [104.4, 100.5, 384.8]
  - [99.7, 107.8, 434.7]
  - [97.2, 101.4, 385.7]
  - [101.9, 96.8, 391.3]
  - [107.8, 94.5, 409.9]
- - [91.7, 106.7, 423.0]
  - [94.8, 107.5, 364.7]
  - [96.7, 93.0, 396.0]
  - [105.9, 94.6, 364.2]
  - [98.1, 94.0, 367.3]
  - [101.6, 96.0, 413.8]
  - [94.0, 108.8, 389.2]
  - [92.1, 102.6, 434.2]
  - [98.8, 109.1, 400.0]
