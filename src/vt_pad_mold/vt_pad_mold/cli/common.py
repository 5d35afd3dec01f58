"""Arguments every verb shares: the pad file and where its magnet grid comes from."""

from __future__ import annotations

import argparse


def add_pad_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('pad', metavar='PAD.yaml',
                        help='pad file: outline, thickness, magnet, mold, spacer, casting and bom sections '
                             '(lengths in mm) and usually the layout block (metres, as in the rig file)')
    parser.add_argument('--rig', default=None, metavar='RIG.yaml',
                        help="take the magnet grid from this rig file's sensor.layout (the layout the overlay "
                             "draws); a layout block in the pad file must then agree with it")


def add_prices_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--prices', default=None, metavar='PRICES.yaml',
                        help="price table for the bill of materials (default: the pad file's bom.prices, "
                             'relative to the pad file)')
