"""The instanced far level's drawn mesh: one copy of the far body per far
character, joined into one mesh (far_instances.py poses it every frame).

Copies are made with NumPy from the bodies' own arrays (positions, faces,
materials, smooth flags, UV maps), never vertex by vertex in Python, so
10,000 characters take a second. Each copy's vertices carry point
attributes the node group and the artist's shader read:

* `mp_character` (int): the character's row in its table;
* `mp_vertex` (int): where the vertex's positions start in the pose atlas
  (its variant's block plus the vertex's index in the body);
* `mp_vertex_count` (int): vertices of its body variant (the atlas stride);
* `mp_variation` (float): the character's variation value (variation.py),
  read by an Attribute node of type Geometry;
* `mp_colour` (colour): the body palette's colour of that value (the
  viewport's Attribute colour).
"""
from __future__ import annotations

import bpy
import numpy as np

from . import tags

CHARACTER = "mp_character"
VERTEX = "mp_vertex"
VERTEX_COUNT = "mp_vertex_count"
COLOUR = "mp_colour"


class BodyArrays:
    """What a copy needs of one body mesh, as arrays."""

    def __init__(self, mesh):
        V, L, P = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
        self.co = _get(mesh.vertices, "co", np.float32, V * 3).reshape(V, 3)
        self.corner_verts = _get(mesh.loops, "vertex_index", np.int64, L)
        self.loop_start = _get(mesh.polygons, "loop_start", np.int64, P)
        self.material = _get(mesh.polygons, "material_index", np.int64, P)
        self.smooth = _get(mesh.polygons, "use_smooth", bool, P)
        self.uv = {}
        for layer in mesh.uv_layers:
            self.uv[layer.name] = _get(layer.data, "uv", np.float32, L * 2).reshape(L, 2)
        self.materials = list(mesh.materials)


def _get(collection, prop: str, dtype, size: int) -> np.ndarray:
    out = np.empty(size, dtype=dtype)
    if size:
        collection.foreach_get(prop, out)
    return out


def _starts(counts: np.ndarray) -> np.ndarray:
    return np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64) if len(counts) else counts


def copies_mesh(name: str, bodies, variant: np.ndarray, origins: np.ndarray, atlas_base, variation: np.ndarray,
                colours: np.ndarray):
    """A tagged mesh of one copy per character: bodies [BodyArrays] (one per
    variant), variant (C,) which body each character has, origins (C, 3)
    where each copy's rest body is put (the mesh before the node group
    poses it), atlas_base [int] per variant (far_instances' atlas layout),
    variation (C,) and colours (C, 3) per character."""
    variant = np.asarray(variant, dtype=np.int64)
    V = np.array([len(b.co) for b in bodies], dtype=np.int64)[variant]
    L = np.array([len(b.corner_verts) for b in bodies], dtype=np.int64)[variant]
    P = np.array([len(b.loop_start) for b in bodies], dtype=np.int64)[variant]
    v0, l0, p0 = _starts(V), _starts(L), _starts(P)
    nv, nl, npoly = int(V.sum()), int(L.sum()), int(P.sum())
    co = np.empty((nv, 3), np.float32)
    corner = np.empty(nl, np.int64)
    loop_start = np.empty(npoly, np.int64)
    material = np.empty(npoly, np.int64)
    smooth = np.empty(npoly, bool)
    uv = {n: np.zeros((nl, 2), np.float32) for b in bodies for n in b.uv}
    point = {CHARACTER: np.repeat(np.arange(len(variant)), V), VERTEX_COUNT: np.repeat(V, V),
             VERTEX: np.empty(nv, np.int64)}
    materials = []
    for k, body in enumerate(bodies):
        cs = np.flatnonzero(variant == k)
        if not len(cs):
            continue
        remap = np.array([_material_slot(materials, m) for m in body.materials] or [0], np.int64)
        vi = v0[cs, None] + np.arange(len(body.co))
        co[vi] = body.co[None] + np.asarray(origins, np.float32)[cs, None]
        point[VERTEX][vi] = atlas_base[k] + np.arange(len(body.co))
        li = l0[cs, None] + np.arange(len(body.corner_verts))
        corner[li] = body.corner_verts[None] + v0[cs, None]
        for n, a in body.uv.items():
            uv[n][li] = a[None]
        pi = p0[cs, None] + np.arange(len(body.loop_start))
        loop_start[pi] = body.loop_start[None] + l0[cs, None]
        material[pi] = remap[np.minimum(body.material, len(remap) - 1)][None]
        smooth[pi] = body.smooth[None]
    mesh = bpy.data.meshes.new(name)
    tags.tag(mesh)
    mesh.vertices.add(nv)
    mesh.loops.add(nl)
    mesh.polygons.add(npoly)
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.polygons.foreach_set("loop_start", loop_start.astype(np.int32))
    mesh.loops.foreach_set("vertex_index", corner.astype(np.int32))
    mesh.polygons.foreach_set("material_index", material.astype(np.int32))
    mesh.polygons.foreach_set("use_smooth", smooth)
    mesh.update(calc_edges=True)
    for n, a in uv.items():
        mesh.uv_layers.new(name=n).data.foreach_set("uv", a.ravel())
    for m in materials:
        mesh.materials.append(m)
    for n, a in point.items():
        mesh.attributes.new(n, 'INT', 'POINT').data.foreach_set("value", a.astype(np.int32))
    from . import variation as variation_mod
    per_vertex = np.repeat(np.asarray(variation, np.float32), V)
    mesh.attributes.new(variation_mod.PROPERTY, 'FLOAT', 'POINT').data.foreach_set("value", per_vertex)
    rgba = np.concatenate((np.asarray(colours, np.float32), np.ones((len(variant), 1), np.float32)), axis=1)
    colour = mesh.color_attributes.new(COLOUR, 'FLOAT_COLOR', 'POINT')
    colour.data.foreach_set("color", np.repeat(rgba, V, axis=0).ravel())
    mesh.color_attributes.active_color = colour
    return mesh


def _material_slot(materials: list, m) -> int:
    """The index of material `m` in the joined mesh's list (appended once)."""
    for k, have in enumerate(materials):
        if have == m:
            return k
    materials.append(m)
    return len(materials) - 1
