"""Prop patches in the add-on (bpy wheel, real data): patch boxes on imported
prop takes built into a real Bandai walking-tile library (same numbers as
`motionpatch build-patch`), placed objects linked to patches, the layout the
crowd gets, undo, bad boxes, and a bake where characters use the prop."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import motionpatch
from motionpatch import props
from addon_fixtures import addon, blank, bpy, registered_addon  # noqa: F401
from addon_props_fixtures import BOX_TAKE, OBSTACLE_TAKES, mocap_file, tile_library  # noqa: F401


def import_take(context, path, scale, mode):
    s = context.scene.motion_patches
    s.import_guess_units = False  # this scale and rule, not the guess
    s.import_scale = scale
    s.position_mode = mode
    s.rotate_mode = 'QUATERNION'
    assert bpy.ops.motion_patches.import_bvh(filepath=str(path)) == {'FINISHED'}
    src = s.sources[len(s.sources) - 1]
    assert src.motion_type == 'PROP' or "001_14" in str(path)
    src.motion_type = 'PROP'
    return src.armature


def activate(context, ob):
    for o in context.selected_objects:
        o.select_set(False)
    ob.select_set(True)
    context.view_layer.objects.active = ob


def suggest(context, armature, kind):
    activate(context, armature)
    assert bpy.ops.motion_patches.box_suggest(kind=kind) == {'FINISHED'}
    return context.active_object


def take_box(context, box):
    from motion_patches import prop_boxes
    take = box.motion_patches_box.take
    path = bpy.path.abspath(next(s.filepath for s in context.scene.motion_patches.sources if s.armature == take))
    return prop_boxes.box_in_take(box, take, prop_boxes.take_frame(context, take, path))


@pytest.fixture
def box_scene(blank, tile_library):
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    arm = import_take(blank, mocap_file(BOX_TAKE), 0.01, 'add')
    box = suggest(blank, arm, 'box')
    return blank, arm, box, tile_library


def test_box_object_is_the_take_box(box_scene):
    """Imported as the builder reads it (cm -> m, iClone 'add'): the box
    object's own location / Z rotation / 2 x scale are the take box."""
    context, arm, box, _ = box_scene
    db = props.load_prop_takes(mocap_file(BOX_TAKE))
    want = props.suggest_box(db, 0, "box").box
    assert tuple(box.location) == pytest.approx((want.cx, want.cy, want.cz), abs=1e-4)
    assert box.rotation_euler.z == pytest.approx(want.yaw, abs=1e-5)
    assert tuple(2 * box.scale) == pytest.approx((want.sx, want.sy, want.sz), abs=1e-4)
    got = take_box(context, box)
    assert got == pytest.approx((want.cx, want.cy, want.cz, want.sx, want.sy, want.sz, want.yaw), abs=1e-4)
    # Imported with the other position rule, the armature sits lower by the
    # root OFFSET; a box lined up with it means the same take box.
    other = import_take(context, mocap_file(BOX_TAKE), 0.01, 'replace')
    box2 = suggest(context, other, 'box')
    assert take_box(context, box2) == pytest.approx(got, abs=1e-4)
    raw = motionpatch.load_bvh(mocap_file(BOX_TAKE))
    offset = np.asarray(raw.skeleton.offsets)[0] * 0.01
    assert box.location.z - box2.location.z == pytest.approx(offset[1], abs=1e-3)  # file Y up = Blender Z


def test_take_path_lines_up_with_the_take(box_scene):
    """Show Take Path: the pelvis ground path of the take (body_tracks, the
    builder's own) in the armature's world, edges along it."""
    context, arm, box, _ = box_scene
    activate(context, box)  # the box's take
    assert bpy.ops.motion_patches.take_path() == {'FINISHED'}
    ob = bpy.data.objects[f"MP Path {arm.name}"]
    tracks = motionpatch._core.props.body_tracks(props.load_prop_takes(mocap_file(BOX_TAKE)))
    pelvis = np.asarray(tracks["pelvis_pos"])
    verts = np.array([ob.matrix_world @ v.co for v in ob.data.vertices])
    np.testing.assert_allclose(verts[:len(pelvis), :2], pelvis[:, :2], atol=1e-4)  # imported as the builder reads it
    assert len(ob.data.edges) == len(pelvis) - 1 and ob.parent == arm
    # The overlay draws the same path next to the box.
    from motion_patches import prop_overlay
    pts = prop_overlay.take_path_points(context, arm, str(mocap_file(BOX_TAKE)))
    np.testing.assert_allclose(np.array(pts), np.array([v.co for v in ob.data.vertices][:len(pelvis)]), atol=1e-5)


def test_build_box_into_tile_library_equals_cli(box_scene, tmp_path):
    context, arm, box, library = box_scene
    copy = tmp_path / "cli.mpl"
    copy.write_bytes(library.read_bytes())
    assert bpy.ops.motion_patches.build_props() == {'FINISHED'}
    lib = motionpatch.load_library(str(library))
    assert [p.kind for p in lib.patches] == ["tile", "prop"]
    patch = lib.patch(1)
    assert patch.name == "box" and len(patch.connections) > 0
    from motion_patches import prop_boxes
    r = subprocess.run([sys.executable, "-m", "motionpatch", "build-patch", str(mocap_file(BOX_TAKE)), "--kind", "box",
                        "--box=" + prop_boxes.format_box(take_box(context, box)), "--out", str(copy), "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    import json
    cli = json.loads(r.stdout)["patches"][0]
    summary = context.scene.motion_patches_props.summary
    assert summary == (f"box: {cli['entries']} entries, {cli['connections']} connections, {cli['removed']} removed")
    theirs = motionpatch.load_library(str(copy)).patch(1)
    assert (len(theirs.entries), len(theirs.exits), len(theirs.connections)) == \
        (len(patch.entries), len(patch.exits), len(patch.connections))
    np.testing.assert_allclose(theirs.samples["x"], patch.samples["x"], atol=1e-4)
    assert lib.motion.joint_names == motionpatch.load_library(str(copy)).motion.joint_names


def test_obstacle_from_two_takes_through_build(blank, tile_library):
    """Two SFU takes, one box each, one patch name: the main Build (no
    Walk/Turn sources: prop patches only, into the library that is there)."""
    s = blank.scene.motion_patches
    s.library_path = str(tile_library)
    boxes = []
    for rel in OBSTACLE_TAKES:
        arm = import_take(blank, mocap_file(rel), 0.0254, 'replace')
        boxes.append(suggest(blank, arm, 'obstacle'))
    boxes[1].scale = boxes[0].scale           # one prop, one size
    boxes[1].location.z = boxes[0].location.z
    for b in boxes:
        b.motion_patches_box.patch_name = "hurdle"
    assert bpy.ops.motion_patches.build() == {'FINISHED'}
    lib = motionpatch.load_library(str(tile_library))
    assert [p.name for p in lib.patches] == ["walk", "hurdle"]
    text = blank.scene.motion_patches_props.summary
    assert text.startswith(f"hurdle: {len(lib.patch(1).entries)} entries, {len(lib.patch(1).connections)} connections")


def built(context):
    assert bpy.ops.motion_patches.build_props() == {'FINISHED'}
    return motionpatch.load_library(bpy.path.abspath(context.scene.motion_patches.library_path))


def prop_object(context, x, y, yaw_deg):
    mesh = bpy.data.meshes.new("Crate")
    mesh.from_pydata([(-0.3, -0.3, 0), (0.3, -0.3, 0), (0.3, 0.3, 0), (-0.3, 0.3, 0)], [], [(0, 1, 2, 3)])
    ob = bpy.data.objects.new("Crate", mesh)
    context.collection.objects.link(ob)
    ob.location = (x, y, 0.0)
    ob.rotation_euler = (0.0, 0.0, math.radians(yaw_deg))
    context.view_layer.update()
    return ob


def test_link_instance_layout_and_undo(box_scene, monkeypatch):
    context, arm, box, library = box_scene
    lib = built(context)
    assert [p.name for p in context.scene.motion_patches_props.patches] == ["box"]
    ob = prop_object(context, 1.25, -0.8, 30.0)
    activate(context, ob)
    context.scene.motion_patches_props.link_patch = "box"
    bpy.ops.ed.undo_push(message="before link")
    assert bpy.ops.motion_patches.link_prop() == {'FINISHED'}
    bpy.ops.ed.undo_push(message="link")
    assert ob.motion_patches_prop.patch == "box"
    # Undo restores the unlinked object (headless, the UNDO steps are pushed by hand); redo links again.
    bpy.ops.ed.undo()
    assert bpy.data.objects["Crate"].motion_patches_prop.patch == ""
    bpy.ops.ed.redo()
    ob = bpy.data.objects["Crate"]
    link = ob.motion_patches_prop
    assert link.patch == "box"
    link.capacity, link.use_probability = 2, 0.8
    from motion_patches import prop_instances, prop_overlay
    insts = prop_instances.instances(context.scene, lib)
    assert len(insts) == 1
    i = insts[0]
    m = ob.matrix_world
    assert (i["x"], i["y"]) == pytest.approx((m.translation.x, m.translation.y), abs=1e-6)
    assert i["yaw"] == pytest.approx(math.radians(30.0), abs=1e-6)
    assert (i["patch"], i["capacity"], i["use_probability"]) == ("box", 2, pytest.approx(0.8))
    # The layout the crowd operator builds holds the instance.
    from motion_patches import engine
    seen = {}

    def fake_make_crowd(library, layout, settings, goal=None):
        seen["layout"] = layout
        raise RuntimeError("stop after the layout")
    monkeypatch.setattr(engine, "make_crowd", fake_make_crowd)  # what Bake Crowd calls
    s = context.scene.motion_patches
    from motion_patches import layout_grid
    s.grid_object = layout_grid.create_grid(context, 4, 4, lib.patch(0).size[0], (-3.2, -3.2))
    with pytest.raises(RuntimeError, match="stop after the layout"):
        bpy.ops.motion_patches.bake_crowd()
    layout = seen["layout"]
    assert [p.name for p in layout.props] == [ob.name]
    p = layout.props[0]
    assert (p.patch, p.x, p.y, p.yaw) == ("box", pytest.approx(m.translation.x), pytest.approx(m.translation.y),
                                         pytest.approx(math.radians(30.0)))
    assert layout.resolve_props(lib)[0][1] == 1  # patch index of "box"
    # Overlay: entry arrows start on the placed patch box's sides.
    entries = prop_overlay.instance_lines(lib, insts)[prop_overlay.ENTRY_COLOUR]
    patch = lib.patch(1)
    sx, sy = patch.size[:2]
    c, sn = math.cos(i["yaw"]), math.sin(i["yaw"])
    for (x0, y0), _ in entries[::3]:
        u = (x0 - i["x"]) * c + (y0 - i["y"]) * sn        # back into the centred patch frame
        v = -(x0 - i["x"]) * sn + (y0 - i["y"]) * c
        assert min(abs(abs(u) - sx / 2), abs(abs(v) - sy / 2)) < 1e-4
    assert len(entries) == 3 * len(patch.entries)
    # What the overlay would draw: the box's take path and the placed patch.
    s.show_overlay = True
    drawn = dict(prop_overlay.batches(context))
    assert len(drawn[prop_overlay.ENTRY_COLOUR]) == 2 * len(entries)
    assert len(drawn[prop_overlay.PATH_COLOUR]) > 0


@pytest.mark.parametrize("bad", ["empty", "far", "no_take"])
def test_bad_box_reports_and_leaves_library(box_scene, bad):
    context, arm, box, library = box_scene
    before = library.read_bytes()
    if bad == "empty":
        box.scale = (0.0, 0.0, 0.0)
    elif bad == "far":
        box.location.x += 60.0
    else:
        box.motion_patches_box.take = None
    with pytest.raises(RuntimeError) as e:  # operator errors surface as RuntimeError in bpy.ops
        bpy.ops.motion_patches.build_props()
    msg = str(e.value)
    assert {"empty": "is empty", "far": "never crossed", "no_take": "choose the take"}[bad] in msg
    assert box.name in msg or "box" in msg
    assert library.read_bytes() == before


def test_bake_uses_linked_prop(box_scene, monkeypatch):
    """A crowd on a 6 x 6 grid with the box placed in the middle: the runtime
    plays the box patch, and on Blender's evaluated baked poses the
    characters playing it are inside the placed patch box (the instance pose
    reached the bake)."""
    context, arm, box, library = box_scene
    lib = built(context)
    if not hasattr(motionpatch.Crowd, "prop_stats"):
        pytest.skip("this motionpatch build's crowd runtime has no props")
    s = context.scene.motion_patches
    size = lib.patch(0).size[0]
    from motion_patches import layout_grid
    s.grid_object = layout_grid.create_grid(context, 6, 6, size, (-3 * size, -3 * size))
    ob = prop_object(context, 0.3, 0.2, 20.0)
    ob.motion_patches_prop.patch = "box"
    ob.motion_patches_prop.use_probability = 1.0
    s.characters, s.duration, s.seed = 8, 30.0, 3
    s.body_mesh = False
    from motion_patches import engine, prop_instances
    seen = {}
    make_crowd = engine.make_crowd

    def recording(library, layout, settings, goal=None):
        seen["args"] = (library, layout)
        return make_crowd(library, layout, settings, goal)
    monkeypatch.setattr(engine, "make_crowd", recording)  # what Bake Crowd calls
    assert bpy.ops.motion_patches.bake_crowd() == {'FINISHED'}
    # The same crowd again (same seed: the same motion), frame by frame, to
    # know who plays the prop patch when.
    library, layout = seen["args"]
    crowd = motionpatch.Crowd(library, layout, characters=s.characters, seed=s.seed,
                              avoidance_radius=s.avoidance_radius, behaviour=s.behaviour,
                              **prop_instances.crowd_options(context.scene))
    frames = int(round(s.duration * crowd.fps))
    kinds, roots = [], []
    for _ in range(frames):
        r = crowd.step(1)
        roots.append(r.root_positions[:, 0].copy())
        kinds.append(crowd.segment_kinds().copy())
    stats = crowd.prop_stats()[0]
    assert stats["name"] == ob.name and stats["blocked"] > 0
    assert stats["bridges_in"] > 0, f"the props connect step found no bridge into the placed box ({stats})"
    assert stats["uses"] > 0 and stats["patch_connections"] > 0
    kinds, roots = np.array(kinds), np.array(roots)       # (frames, characters)
    playing = np.argwhere(kinds == 2)                       # (frame, character) inside the box patch
    assert len(playing)
    from motion_patches import bake
    chars = sorted((o for o in bpy.data.collections[bake.CROWD_COLLECTION].objects if o.type == 'ARMATURE'),
                   key=lambda o: o.name)
    assert len(chars) == 8
    patch = lib.patch(1)
    sx, sy = patch.size[:2]
    c, sn = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    root = lib.motion.joint_names[0]
    pelvis = lib.motion.joint_names[motionpatch._core.props.locomotion_joint(lib.motion.skeleton)]
    scene = context.scene
    checked = 0
    for f, k in playing[:: max(1, len(playing) // 60)]:
        scene.frame_set(int(f) + 1)                          # Blender frame = crowd frame + 1
        ch = chars[k]
        head = ch.matrix_world @ ch.pose.bones[root].head
        assert tuple(head) == pytest.approx(tuple(roots[f, k]), abs=2e-3)  # the baked character is that one
        p = ch.matrix_world @ ch.pose.bones[pelvis].head
        u = (p.x - 0.3) * c + (p.y - 0.2) * sn
        v = -(p.x - 0.3) * sn + (p.y - 0.2) * c
        assert abs(u) < sx / 2 + 0.05 and abs(v) < sy / 2 + 0.05, (f, ch.name, u, v)
        checked += 1
    assert checked > 0


def test_overlay_places_parts_as_the_core_does(blank, tile_library):
    """The overlay's part poses (prop and row) equal the props connect step's
    (native/props/connect.h, the runtime's placement)."""
    core = motionpatch._core.props
    if not hasattr(core, "connect_prop"):
        pytest.skip("this build has no props connect step")
    from motion_patches import prop_overlay
    files = [str(mocap_file(t)) for t in OBSTACLE_TAKES]
    from addon_props_fixtures import suggested
    boxes = suggested(props.load_prop_takes(files), "obstacle")
    lib = props.build_patch_into(files, "extensible", boxes, str(tile_library), name="hurdles").library
    lib = props.build_patch_into(files, "obstacle", boxes, lib, name="hurdle").library
    size = lib.patch(0).size[0]
    types = np.ones((8, 8), np.uint8)
    cells = np.zeros((8, 8), np.int32)
    names = [p.name for p in lib.patches]
    for name, x, y, yaw, periods in (("hurdle", 0.3, 0.2, 0.4, 0), ("hurdles.lower", -1.5, 0.2, 0.4, 1),
                                     ("hurdles.lower", -2.0, -1.0, -2.8, 0)):
        k = names.index(name)
        want = core.connect_prop(lib, types, cells, (-4 * size, -4 * size), ("p", k, x, y, yaw, periods))
        got = prop_overlay.placed_parts(lib, k, x, y, yaw, periods)
        assert [g[0] for g in got] == list(want["part_patch"])
        np.testing.assert_allclose([g[1:] for g in got], want["part_pose"], atol=1e-6)
    # Linked objects: a row by its base name with periods, a single prop must have none.
    from motion_patches import prop_instances
    row = prop_object(blank, -1.5, 0.2, math.degrees(0.4))
    row.motion_patches_prop.patch, row.motion_patches_prop.periods = "hurdles", 2
    insts = prop_instances.instances(blank.scene, lib)
    layout = prop_instances.with_props(motionpatch.Layout.grid(8, 8, origin=(-4 * size, -4 * size)), insts)
    (name, k, x, y, yaw, periods, capacity, _), = layout.resolve_props(lib)
    assert (name, k, periods, capacity) == (row.name, names.index("hurdles.lower"), 2, 1)
    assert (x, y, yaw) == pytest.approx((-1.5, 0.2, 0.4), abs=1e-6)
    single = prop_object(blank, 0.3, 0.2, 0.0)
    single.motion_patches_prop.patch, single.motion_patches_prop.periods = "hurdle", 1
    with pytest.raises(ValueError, match="periods are for rows"):
        prop_instances.instances(blank.scene, lib)
    single.motion_patches_prop.patch = "no_such_patch"
    with pytest.raises(ValueError, match="no prop patch 'no_such_patch'"):
        prop_instances.instances(blank.scene, lib)


def test_mark_box_takes_the_active_prop_take_and_suggest_undoes(blank):
    arm = import_take(blank, mocap_file(BOX_TAKE), 0.01, 'add')
    mesh = bpy.data.meshes.new("Equipment")
    mesh.from_pydata([(-1.5, -2.8, 0), (-0.9, -2.8, 0), (-0.9, -2.2, 1.6)], [], [(0, 1, 2)])
    prop = bpy.data.objects.new("Equipment", mesh)
    blank.collection.objects.link(prop)
    activate(blank, prop)
    assert bpy.ops.motion_patches.mark_patch_box() == {'FINISHED'}
    box = blank.active_object
    assert box.motion_patches_box.take == arm  # the active source is the prop take
    assert tuple(2 * box.scale) == pytest.approx((0.6, 0.6, 1.6), abs=1e-6)
    bpy.ops.ed.undo_push(message="marked")
    activate(blank, arm)
    assert bpy.ops.motion_patches.box_suggest(kind='box') == {'FINISHED'}
    bpy.ops.ed.undo_push(message="Suggest Box")
    assert len([o for o in bpy.data.objects if "motion_patches_box" in o]) == 2
    bpy.ops.ed.undo()
    assert len([o for o in bpy.data.objects if "motion_patches_box" in o]) == 1
