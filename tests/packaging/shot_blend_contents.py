"""Print, as JSON, what a saved main-job .blend shows (run in a fresh
process: bpy keeps one file per process; no add-on registered, so this
reads plain Blender data). Usage: shot_blend_contents.py SHOT.blend

skeletons: {bone count: baked characters}; colours: distinct clothing
colours (the colour ramp of each character mesh's material evaluated at
its object's mp_variation, the way the Attribute node reads it);
unread: character meshes whose material has no Attribute node reading
mp_variation; tiles: the grid's painted tile names with their cell
counts; styles: {mp_style: characters}."""
import json
import sys
from collections import Counter

import bpy


def reads_object_variation(node, seen=()):
    """Whether `node` or a node upstream of it is an Object Attribute node
    reading mp_variation (the far level adds a Geometry one beside it, 0 on
    near characters, so the ramp's input may come through a Math node)."""
    if node in seen:
        return False
    if node.type == 'ATTRIBUTE':
        return node.attribute_type == 'OBJECT' and node.attribute_name == "mp_variation"
    return any(reads_object_variation(i.links[0].from_node, seen + (node,))
               for i in node.inputs if i.is_linked)


def ramp_colour(material, value):
    """The material's colour for `value`: its ColorRamp fed (directly or
    through other nodes) by an Object Attribute node named mp_variation, or
    None when it has none."""
    if material is None or not material.use_nodes:
        return None
    for node in material.node_tree.nodes:
        if node.type == 'VALTORGB' and reads_object_variation(node):
            return tuple(round(c, 4) for c in node.color_ramp.evaluate(value)[:3])
    return None


def main(path):
    bpy.ops.wm.open_mainfile(filepath=path)
    chars = [o for o in bpy.data.objects if o.type == 'ARMATURE' and o.get("motion_patches_generated")]
    skeletons = Counter(len(o.data.bones) for o in chars)
    colours, unread = set(), 0
    for ob in bpy.data.objects:
        if ob.type != 'MESH' or ob.parent not in chars or "mp_variation" not in ob:
            continue
        colour = ramp_colour(ob.active_material, float(ob["mp_variation"]))
        if colour is None:
            unread += 1
        else:
            colours.add(colour)
    grid = next(o for o in bpy.data.objects if o.get("motion_patches_grid") is not None)
    names = json.loads(grid.get("motion_patches_tile_names", "[]"))
    attr = grid.data.attributes.get("mp_tile")
    codes = Counter(d.value for d in attr.data) if attr is not None else Counter()
    tiles = {names[c - 1]: n for c, n in codes.items() if c > 0}
    styles = Counter(str(o["mp_style"]) for o in chars if "mp_style" in o)
    print(json.dumps({"characters": len(chars), "skeletons": dict(skeletons), "colours": len(colours),
                      "unread": unread, "tiles": tiles, "styles": dict(styles)}))


if __name__ == "__main__":
    main(sys.argv[-1])
