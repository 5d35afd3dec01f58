"""The preview sheet: every printed part in print pose, the closed secondary mold and the cast pad in section.

One image, six tiles at one common scale (so the parts compare), each labelled with its role and
size. The sections are cut through the magnet row nearest the pad centre and seen from the cut
side, so the seated magnets, both pours and the fill line show.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from vt_pad_mold.cad import to_arrays, union
from vt_pad_mold.errors import OutputError
from vt_pad_mold.parts import PadParts
from vt_pad_mold.render import MeshItem, View, projected_bounds, put_lines, render

if TYPE_CHECKING:
    from manifold3d import Manifold

COLOURS: dict[str, tuple[int, int, int]] = {  # BGR
    'mold_1': (225, 175, 95), 'mold_2': (90, 180, 235), 'mold_3': (120, 205, 130), 'spacer': (185, 185, 185),
    'first_pour': (150, 120, 235), 'second_pour': (205, 190, 250), 'magnets': (75, 70, 70),
}
TILE = (520, 420)
HEADER = 56
LABEL = 52


#: Sections are seen from lower down (the cut face) and drawn larger than the parts.
SECTION_VIEW = View(elevation_deg=20.0)
SECTION_ZOOM = 1.5


@dataclasses.dataclass(frozen=True)
class Tile:
    title: str
    note: str
    items: list[MeshItem]
    view: View = View()
    zoom: float = 1.0


def _item(solid: Manifold, name: str) -> MeshItem:
    vertices, faces = to_arrays(solid)
    return vertices, faces, COLOURS[name]


def _size_note(solid: Manifold) -> str:
    x0, y0, z0, x1, y1, z1 = solid.bounding_box()
    return f'{x1 - x0:.1f} x {y1 - y0:.1f} x {z1 - z0:.1f} mm, {solid.volume() / 1000:.2f} cm^3'


def section_y(pad_parts: PadParts) -> float:
    """y (mm) of the magnet row nearest the pad centre: where the sections are cut."""
    ys = pad_parts.plan.magnets_xy[:, 1]
    return float(ys[np.argmin(np.abs(ys))])


def tiles(pad_parts: PadParts) -> list[Tile]:
    """The six tiles: four printed parts, then the two sections."""
    out = []
    for name in ('mold_1', 'mold_2', 'mold_3', 'spacer'):
        part = pad_parts[name]
        solid = part.print_solid()
        out.append(Tile(part.title, f'print pose, {_size_note(solid)}', [_item(solid, name)]))
    y = section_y(pad_parts)
    filled = section(pad_parts, ('mold_2', 'mold_3', 'first_pour', 'magnets', 'second_pour'), y)
    note = f'section at y = {y:g} mm, scale x{SECTION_ZOOM:g}'
    out.append(Tile('Molds 2 + 3 closed, poured to the fill line', note, [filled], SECTION_VIEW, SECTION_ZOOM))
    pad = section(pad_parts, ('first_pour', 'magnets', 'second_pour'), y)
    out.append(Tile('Cast pad: first pour, magnets, second pour', note, [pad], SECTION_VIEW, SECTION_ZOOM))
    return out


def section(pad_parts: PadParts, names: tuple[str, ...], y: float) -> MeshItem:
    """The bodies cut at ``y`` (keeping y >= y) and fused, each face coloured by the body it came from.

    Fusing drops the faces where two bodies touch (the pours' interface, the magnets inside the
    silicone), which a painter's algorithm could otherwise paint over the visible ones.
    """
    colour_of, pieces = {}, []
    for name in names:
        piece = pad_parts[name].solid.trim_by_plane((0.0, 1.0, 0.0), y).as_original()
        colour_of[piece.original_id()] = COLOURS[name]
        pieces.append(piece)
    fused = union(pieces)
    mesh = fused.to_mesh64() if hasattr(fused, 'to_mesh64') else fused.to_mesh()
    vertices = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    colours = np.zeros((len(faces), 3))
    bounds = np.asarray(mesh.run_index, dtype=np.int64) // 3
    for k, original in enumerate(mesh.run_original_id):
        colours[bounds[k]:bounds[k + 1]] = colour_of.get(int(original), (0, 0, 255))
    return vertices, faces, colours


def preview_image(pad_parts: PadParts, columns: int = 3) -> np.ndarray:
    """The whole preview sheet as a BGR image (one scale for all parts, sections ``SECTION_ZOOM`` larger)."""
    sheet_tiles = tiles(pad_parts)
    draw_w, draw_h = TILE[0] * 0.9, (TILE[1] - LABEL) * 0.9
    scale = np.inf
    for tile in sheet_tiles:
        lo, hi = projected_bounds(tile.items, tile.view)
        extent = np.maximum(hi - lo, 1e-6) * tile.zoom
        scale = min(scale, draw_w / extent[0], draw_h / extent[1])
    rows = -(-len(sheet_tiles) // columns)
    image = np.full((HEADER + rows * TILE[1], columns * TILE[0], 3), 255, dtype=np.uint8)
    spec = pad_parts.spec
    w, h = spec.pad.outline_mm
    put_lines(image, [f'vt-mold  {spec.source}:  {spec.layout.describe()} ({spec.layout.source}: {spec.layout.field}), '
                      f'pad {w:g} x {h:g} x {spec.pad.thickness_mm:g} mm, magnets {spec.magnet.diameter_mm:g} x '
                      f'{spec.magnet.height_mm:g} mm at {spec.magnet.seat_depth_mm:g} mm depth'],
              (14, 34), scale=0.6)
    for k, tile in enumerate(sheet_tiles):
        r, c = divmod(k, columns)
        x0, y0 = c * TILE[0], HEADER + r * TILE[1]
        picture = render(tile.items, (TILE[0], TILE[1] - LABEL), scale * tile.zoom, tile.view)
        image[y0 + LABEL:y0 + TILE[1], x0:x0 + TILE[0]] = picture
        put_lines(image, [tile.title, tile.note], (x0 + 12, y0 + 22), scale=0.52)
        cv2.rectangle(image, (x0, y0), (x0 + TILE[0] - 1, y0 + TILE[1] - 1), (225, 225, 225), 1)
    return image


def write_preview(pad_parts: PadParts, path: str | Path) -> Path:
    """Render and write the preview PNG; returns its path."""
    path = Path(path)
    if not cv2.imwrite(str(path), preview_image(pad_parts)):
        raise OutputError(f'{path}: OpenCV could not write the preview PNG')
    return path
