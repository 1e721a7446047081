"""The tile grid object: a plane of square cells, one face per cell, whose
material says the cell type. Repainting a cell = assigning another material
to its face (Edit Mode > Assign, or the "Paint cells" operator); the next
bake reads the faces again. The tile type a cell plays (a library tile such
as "run", a transition pair such as "walk>run", or the library's default
tile) is the face attribute "mp_tile" ("Paint tile type"): 0 = default,
n = the n-th name of the object's tile-name list.

Cell (i, j) is the face whose centre lies in
[x0 + i*size, x0 + (i+1)*size) x [y0 + j*size, y0 + (j+1)*size), with (x0, y0)
the object's location (the grid's minimum corner), as motionpatch.Layout.
"""
from __future__ import annotations

import json

import bpy
import numpy as np

from . import tags

#: Cell types, the material each one is painted with, and its viewport colour.
CELL_TYPES = (
    ("walkable", "MP Walkable", (0.32, 0.31, 0.29, 1.0)),
    ("forbidden", "MP Grass", (0.15, 0.45, 0.12, 1.0)),
    ("empty", "MP Empty", (0.02, 0.02, 0.02, 1.0)),
)


def cell_material(kind: str):
    for k, name, colour in CELL_TYPES:
        if k == kind:
            mat = bpy.data.materials.get(name)
            if mat is None:
                mat = bpy.data.materials.new(name)
                mat.diffuse_color = colour
                mat.use_nodes = True
                bsdf = mat.node_tree.nodes.get("Principled BSDF")
                if bsdf is not None:
                    bsdf.inputs["Base Color"].default_value = colour
                    bsdf.inputs["Roughness"].default_value = 0.9
                mat[tags.GENERATED] = "layout"
                mat["motion_patches_cell"] = k
            return mat
    raise ValueError(f"unknown cell type '{kind}' (walkable, forbidden, empty)")


def material_kind(mat) -> str:
    """The cell type a material paints: our tag, else by name ('grass' ->
    forbidden, 'empty' -> empty), else walkable."""
    if mat is None:
        return "walkable"
    kind = mat.get("motion_patches_cell")
    if kind:
        return str(kind)
    name = mat.name.lower()
    if "grass" in name or "forbid" in name:
        return "forbidden"
    if "empty" in name or "hole" in name:
        return "empty"
    return "walkable"


def create_grid(context, width: int, height: int, size: float, origin=(0.0, 0.0), cells=None, name="MP Tile Grid"):
    """A new grid object; `cells` = optional list of kinds, row by row."""
    verts = [(i * size, j * size, 0.0) for j in range(height + 1) for i in range(width + 1)]
    faces = []
    for j in range(height):
        for i in range(width):
            a = j * (width + 1) + i
            faces.append((a, a + 1, a + width + 2, a + width + 1))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    for kind, _, _ in CELL_TYPES:
        mesh.materials.append(cell_material(kind))
    index = {k: n for n, (k, _, _) in enumerate(CELL_TYPES)}
    kinds = list(cells) if cells is not None else ["walkable"] * (width * height)
    if len(kinds) != width * height:
        raise ValueError(f"{len(kinds)} cell types for a {width} x {height} grid")
    mesh.polygons.foreach_set("material_index", np.array([index[k] for k in kinds], dtype=np.int32))
    mesh.update()
    ob = bpy.data.objects.new(name, mesh)
    ob.location = (origin[0], origin[1], 0.0)
    ob[tags.TILE_GRID] = {"width": width, "height": height, "size": size}
    context.collection.objects.link(ob)
    return ob


def is_grid(ob) -> bool:
    return ob is not None and ob.type == 'MESH' and tags.TILE_GRID in ob


def read_grid(ob):
    """(width, height, size, origin (x0, y0), kinds row by row) from a grid object."""
    if not is_grid(ob):
        raise ValueError(f"'{getattr(ob, 'name', None)}' is not a Motion Patches tile grid")
    info = ob[tags.TILE_GRID]
    w, h, size = int(info["width"]), int(info["height"]), float(info["size"])
    x0, y0 = ob.matrix_world.translation.x, ob.matrix_world.translation.y
    kinds = ["empty"] * (w * h)
    mesh = ob.data
    for poly, cell in _face_cells(ob, w, h, size, x0, y0):
        mat = mesh.materials[poly.material_index] if poly.material_index < len(mesh.materials) else None
        kinds[cell] = material_kind(mat)
    return w, h, size, (x0, y0), kinds


def _face_cells(ob, w, h, size, x0, y0):
    """(face, cell index j * w + i) of every face whose centre lies on the grid."""
    for poly in ob.data.polygons:
        c = ob.matrix_world @ poly.center
        i, j = int(np.floor((c.x - x0) / size)), int(np.floor((c.y - y0) / size))
        if 0 <= i < w and 0 <= j < h:
            yield poly, j * w + i


def face_indices(ob) -> dict:
    """{(i, j): face index} of a grid object's cells (for painting cells by
    their grid coordinates)."""
    w, h, size, (x0, y0), _ = read_grid(ob)
    return {(cell % w, cell // w): poly.index for poly, cell in _face_cells(ob, w, h, size, x0, y0)}


TILE_ATTRIBUTE = "mp_tile"


def _tile_names(ob) -> list:
    try:
        names = json.loads(ob.get(tags.TILE_NAMES, "[]"))
    except ValueError:
        return []
    return [str(n) for n in names] if isinstance(names, list) else []


def paint_tile(ob, face_indices, tile):
    """Give faces of the grid a tile type: a library tile name or motion type,
    a transition ("walk>run", "walk>run@west" or "transition"), or None / ""
    for the library's default tile. The library resolves the name at bake time."""
    names = _tile_names(ob)
    code = 0
    if tile:
        if tile not in names:
            names.append(str(tile))
            ob[tags.TILE_NAMES] = json.dumps(names)
        code = names.index(tile) + 1
    attr = ob.data.attributes.get(TILE_ATTRIBUTE)
    if attr is None:
        attr = ob.data.attributes.new(TILE_ATTRIBUTE, 'INT', 'FACE')
    for f in face_indices:
        attr.data[f].value = code
    ob.data.update()


def read_tiles(ob):
    """Tile type per cell, row by row (as read_grid's kinds): a name, or None for the default tile."""
    w, h, size, (x0, y0), _ = read_grid(ob)
    tiles = [None] * (w * h)
    attr = ob.data.attributes.get(TILE_ATTRIBUTE)
    if attr is None:
        return tiles
    names = _tile_names(ob)
    for poly, cell in _face_cells(ob, w, h, size, x0, y0):
        code = attr.data[poly.index].value
        tiles[cell] = names[code - 1] if 0 < code <= len(names) else None
    return tiles


def paint(ob, face_indices, kind: str):
    """Assign the cell type `kind` to faces of the grid (object mode)."""
    mat = cell_material(kind)
    mats = ob.data.materials
    slot = next((n for n, m in enumerate(mats) if m == mat), None)
    if slot is None:
        mats.append(mat)
        slot = len(mats) - 1
    for f in face_indices:
        ob.data.polygons[f].material_index = slot
    ob.data.update()


def cell_of(ob, point):
    w, h, size, (x0, y0), _ = read_grid(ob)
    i, j = int(np.floor((point[0] - x0) / size)), int(np.floor((point[1] - y0) / size))
    if not (0 <= i < w and 0 <= j < h):
        raise ValueError(f"point ({point[0]:.2f}, {point[1]:.2f}) is outside the tile grid")
    return i, j
