"""A simple body for any armature, so a crowd shot renders without assets:
one tapered box per bone, each skinned rigidly to its bone (one vertex
group per bone, weight 1) and deformed by an Armature modifier.

Bones above the pelvis in the hierarchy (e.g. Bandai's static joint_Root,
a bone from the floor to the hips) get no box.
"""
from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector

from . import tags, variation

MATERIAL = "MP Body"


def _pelvis(data):
    for b in data.bones:
        if len(b.children) >= 3:
            return b
    return data.bones[0]


def _ancestors(bone):
    out = set()
    while bone.parent is not None:
        bone = bone.parent
        out.add(bone.name)
    return out


def body_material():
    mat = bpy.data.materials.get(MATERIAL)
    if mat is not None:
        return mat
    mat = bpy.data.materials.new(MATERIAL)
    tags.tag(mat, "body")
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes.get("Principled BSDF")
    # A palette of clothing colours chosen per character by its variation
    # value (variation.py: the object's `mp_variation`, from the crowd seed).
    info = nt.nodes.new("ShaderNodeAttribute")
    info.attribute_type = 'OBJECT'
    info.attribute_name = variation.PROPERTY
    # The instanced far level carries it per vertex (far_copies.py); each
    # lookup is 0 where the other holds it, so their sum is the character's.
    per_vertex = nt.nodes.new("ShaderNodeAttribute")
    per_vertex.attribute_type = 'GEOMETRY'
    per_vertex.attribute_name = variation.PROPERTY
    both = nt.nodes.new("ShaderNodeMath")
    both.operation = 'ADD'
    nt.links.new(info.outputs["Fac"], both.inputs[0])
    nt.links.new(per_vertex.outputs["Fac"], both.inputs[1])
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    palette = list(variation.PALETTE)
    el = ramp.color_ramp.elements
    ramp.color_ramp.interpolation = 'CONSTANT'
    el[0].position, el[0].color = 0.0, palette[0] + (1.0,)
    el[1].position, el[1].color = 1.0 / len(palette), palette[1] + (1.0,)
    for k, c in enumerate(palette[2:], start=2):
        e = el.new(k / len(palette))
        e.color = c + (1.0,)
    nt.links.new(both.outputs[0], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.7
    mat.diffuse_color = (0.6, 0.5, 0.4, 1.0)
    return mat


def build_body_mesh(data, name="MP Body", thickness=0.22, min_width=0.03, max_width=0.16, girth=1.0):
    """Mesh data in the armature's rest space. Box half-width per bone =
    clamp(thickness * length, min_width, max_width) [armature units]; the
    head box is made cubic; the torso and limbs (not the head) x girth."""
    pelvis = _pelvis(data)
    skip = _ancestors(pelvis)
    verts, faces, groups = [], [], []
    quad = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]
    lengths = [b.length for b in data.bones if b.name not in skip]
    typical = float(np.median(lengths)) if lengths else 1.0
    scale = typical / 0.25  # our widths are for a ~1.7 m person with ~0.25 m bones
    for b in data.bones:
        if b.name in skip or b.length < 1e-6:
            continue
        m = b.matrix_local.to_3x3()
        x, y, z = m.col[0], m.col[1], m.col[2]
        length = b.length
        w = min(max(thickness * length, min_width * scale), max_width * scale)
        if b == pelvis:
            w = 0.13 * scale
        elif len(b.children) >= 2:  # chest: shoulders and neck branch here
            w = 0.15 * scale
        is_head = not b.children and b.parent is not None and len(b.parent.children) == 1 and \
            b.parent.parent is not None and len(b.parent.parent.children) >= 3
        if is_head:
            w = max(w, 0.1 * scale)
        else:
            w *= girth
        head, tail = b.head_local, b.tail_local
        taper = 0.75
        base = len(verts)
        for end, k in ((head, 1.0), (tail, taper)):
            for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                verts.append(tuple(end + (x * sx + z * sz) * (w * k)))
        faces.extend(tuple(base + i for i in f) for f in quad)
        groups.append((b.name, list(range(base, base + 8))))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    mesh.materials.append(body_material())
    tags.tag(mesh)
    return mesh, groups


def add_vertex_groups(ob, groups):
    for bone_name, indices in groups:
        vg = ob.vertex_groups.new(name=bone_name)
        vg.add(indices, 1.0, 'REPLACE')


def skinned_body(data, name="MP Body"):
    """(mesh, groups): vertex groups live on objects, so callers apply
    `groups` to every mesh object that uses the mesh."""
    return build_body_mesh(data, name)


#: The generated body's variants: (mesh name, girth); characters get
#: one each (variation.variant, from the seed).
VARIANTS = variation.BODY_VARIANTS


def body_variants(data) -> list:
    """[(mesh, groups)] of every generated body variant for armature `data`."""
    return [build_body_mesh(data, name, girth=k) for name, k in VARIANTS]
