"""Scene settings of the add-on (bpy.types.Scene.motion_patches).

Every tunable carries its unit and limits in its description.
"""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

MOTION_TYPES = (
    ('WALK', "Walk", "Straight walking"),
    ('TURN', "Turn", "Walking turns"),
    ('RUN', "Run", "Running"),
    ('PROP', "Prop", "Interaction with a prop (jump over, sit, climb)"),
    ('OTHER', "Other", "Not used for locomotion tiles"),
)

POSITION_MODES = (
    ('replace', "Replace", "Position channels replace the OFFSET (Blender's importer; Bandai, CMU cgspeed, SFU)"),
    ('add', "Add", "Position channels are added to the OFFSET (iClone CC conversions)"),
)

BEHAVIOURS = (
    ('wander', "Wander", "Characters roam the walkable cells"),
    ('goal', "Go to goal", "Characters walk to the goal object's cell"),
)


def _relative_paths_option():
    """Blender 4.5+ warns on '//' paths unless the property declares it takes them."""
    items = bpy.types.Property.bl_rna.properties.get("is_path_supports_blend_relative")
    return {'PATH_SUPPORTS_BLEND_RELATIVE'} if items is not None else set()


_RELATIVE_OK = _relative_paths_option()


class MotionSource(bpy.types.PropertyGroup):
    """One imported take: its file, tag and the armature it became."""
    filepath: StringProperty(name="File", subtype='FILE_PATH', options=_RELATIVE_OK)
    motion_type: EnumProperty(name="Type", items=MOTION_TYPES, default='WALK',
                              description="What the take shows; the walk tile is built from Walk and Turn "
                                          "takes, a run lane (and walk<->run transitions) from Run takes")
    style: StringProperty(name="Style", default="",
                          description="Walking style: takes of a style build their own tile (walk-STYLE, run-STYLE) "
                                      "for the Crowd panel's Walking styles; empty = the default tile")
    frame_count: IntProperty(name="Frames", min=0)
    fps: FloatProperty(name="FPS", min=0.0)
    use: BoolProperty(name="Use", default=True, description="Use this take when building")
    armature: PointerProperty(name="Armature", type=bpy.types.Object)
    import_scale: FloatProperty(name="Import scale", min=0.0,
                                description="Scale the take was imported with (metres per file unit when guessed)")
    guessed_scale: FloatProperty(name="Guessed m/unit", min=0.0,
                                 description="Metres per file unit the core guessed from the take's proportions "
                                             "(0 = could not be guessed)")
    units: StringProperty(name="Units", description="The unit guess and its evidence (leg length, pelvis height, "
                                                    "walking speed)")


def _overlay_changed(settings, context):
    from . import overlay
    overlay.sync(settings)


def _poll_armature(self, ob):
    return ob.type == 'ARMATURE'


def _character_changed(settings, context):
    from . import retarget_rig  # fills the Retarget mapping of a rig that needs one
    retarget_rig.autofill(context, settings.character)


class CharacterSetMember(bpy.types.PropertyGroup):
    """One armature of the Crowd's character set and how often it is picked."""
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_poll_armature,
                              description="A character of the set (its meshes parented to it go with it)")
    weight: FloatProperty(name="Weight", default=1.0, min=0.0, max=1000.0,
                          description="Relative share of the crowd that gets this armature")


class StyleWeight(bpy.types.PropertyGroup):
    """One walking style of the crowd and how often it is picked (docs/addon.md, Crowd)."""
    style: StringProperty(name="Style", default="default",
                          description="A style of the library's tiles: tile 'TYPE-STYLE' of motion type TYPE is style "
                                      "STYLE, a tile named as its type is 'default'")
    weight: FloatProperty(name="Weight", default=1.0, min=0.0, max=1000.0,
                          description="Relative share of the crowd that walks in this style")


class SceneSettings(bpy.types.PropertyGroup):
    # Mocap
    sources: CollectionProperty(type=MotionSource)
    active_source: IntProperty(default=0)
    import_guess_units: BoolProperty(
        name="Guess units", default=True,
        description="Import every take in metres, Z up, with the scale, up axis and position rule the core "
                    "guesses from its proportions (shown per source); off: use Scale and Positions")
    import_scale: FloatProperty(
        name="Scale", default=1.0, min=1e-6, max=1e6, soft_min=0.001, soft_max=10.0,
        description="Without Guess units: multiplies every length on import, as Blender's importer Scale "
                    "(1.0 keeps file units; 0.01 turns centimetres into metres)")
    position_mode: EnumProperty(name="Positions", items=POSITION_MODES, default='replace',
                                description="Without Guess units: how position channels combine with OFFSET")
    rotate_mode: EnumProperty(
        name="Rotation", default='NATIVE',
        items=(('NATIVE', "Native Euler", "Per-bone Euler order from the file (Blender's importer default)"),
               ('QUATERNION', "Quaternion", "Quaternion rotation channels")))
    # Patches
    guess_units: BoolProperty(
        name="Guess units", default=True,
        description="Guess the metres per file unit of every take from its proportions when building (the Mocap "
                    "panel shows each guess); off: use Metres per unit")
    unit_scale: FloatProperty(
        name="Metres per unit", default=0.01, min=1e-6, max=1000.0,
        description="Length of one file unit in metres when building without Guess units (0.01 centimetres, "
                    "0.0254 inches)")
    tile_size: FloatProperty(name="Tile size", default=1.6, min=0.5, max=10.0, unit='LENGTH',
                             description="Side of a square floor tile [m]")
    library_path: StringProperty(name="Library", subtype='FILE_PATH', default="//motion_patches.mpl",
                                 options=_RELATIVE_OK,
                                 description="Library file; '//' = next to the .blend")
    summary: StringProperty(name="Summary", default="",
                            description="Last build: entries, connections, completeness")
    build_progress: FloatProperty(name="Progress", min=0.0, max=1.0, subtype='FACTOR')
    build_stage: StringProperty(name="Stage")
    building: BoolProperty(default=False)
    # Layout
    grid_width: IntProperty(name="Cells X", default=6, min=1, max=256)
    grid_height: IntProperty(name="Cells Y", default=6, min=1, max=256)
    grid_object: PointerProperty(name="Grid", type=bpy.types.Object)
    paint_tile: StringProperty(name="Tile type", default="",
                               description="Tile type Paint Tile Type gives the selected cells: a library tile "
                                           "(run), a transition pair (walk>run) or empty for the default tile")
    # Crowd
    characters: IntProperty(name="Characters", default=10, min=1, max=10000)
    seed: IntProperty(name="Seed", default=1, min=0)
    duration: FloatProperty(name="Duration", default=10.0, min=0.1, max=3600.0, unit='TIME_ABSOLUTE',
                            description="Simulated time [s]")
    behaviour: EnumProperty(name="Behaviour", items=BEHAVIOURS, default='wander')
    goal_object: PointerProperty(name="Goal", type=bpy.types.Object,
                                 description="Object whose position is the goal cell")
    start_tile_type: StringProperty(name="Start on tile type", default="",
                                    description="Tile type (as painted in the Layout panel, e.g. run) on which "
                                                "Share of the crowd starts; empty = everybody starts anywhere")
    start_share: FloatProperty(name="Share", default=0.0, min=0.0, max=1.0, subtype='FACTOR',
                               description="Part of the crowd (picked from the seed) that starts on cells of "
                                           "Start on tile type; the others start anywhere")
    avoidance_radius: FloatProperty(name="Radius", default=0.4, min=0.0, max=5.0, unit='LENGTH',
                                    description="Characters keep this far apart [m]")
    segment_turns: EnumProperty(
        name="Turns in segments", default='OFF',
        items=(('OFF', "Off", "A character that entered a tile connection plays it to its exit"),
               ('DEFAULT', "Default", "A character may leave its connection mid-way for another of the same tile "
                                      "when a repainted cell, the goal or avoidance calls for it (close poses only)"),
               ('WIDE', "Wide", "As Default with looser tolerances: reacts about 3.5x faster to a repainted cell, "
                                "fewer close encounters, more CPU per crowd")),
        description="Turns inside a segment (docs/runtime.md): when a character may leave its tile connection "
                    "before the exit")
    character: PointerProperty(name="Character", type=bpy.types.Object, poll=_poll_armature,
                               description="Armature to animate: any armature in the scene (bone names = library "
                                           "joints: played directly; any other rig: retargeted through the "
                                           "Retarget mapping); empty = an armature built from the library skeleton",
                               update=lambda self, context: _character_changed(self, context))
    character_set: CollectionProperty(type=CharacterSetMember, name="Character set",
                                      description="Several armatures assigned to characters by weight "
                                                  "(deterministic from the seed); empty = Character alone")
    style_weights: CollectionProperty(type=StyleWeight, name="Walking styles",
                                      description="Walking styles assigned to characters by weight (deterministic "
                                                  "from the seed); empty = everybody plays the layout's tiles")
    body_mesh: BoolProperty(name="Generate body", default=True,
                            description="Skin a simple generated body to every character "
                                        "(a user mesh parented to the character is used instead)")
    lod_distance: FloatProperty(name="LOD distance", default=0.0, min=0.0, max=10000.0, unit='LENGTH',
                                description="Characters that never come this close to the scene camera get the "
                                            "far level for the whole shot (0 = auto: crowds of more than 'Auto "
                                            "LOD above' characters, beyond the distance where instanced poses "
                                            "are under a pixel of the render; smaller crowds none)")
    lod_auto_above: IntProperty(name="Auto LOD above", default=100, min=0, max=10000,
                                description="Crowds of more than this many characters are large: LOD distance 0 "
                                            "picks a distance for them, Far level Auto instanced poses "
                                            "(10000 = never)")
    lod_far: EnumProperty(
        name="Far level", default='AUTO',
        items=(('AUTO', "Auto", "Instanced poses for large crowds (more than 'Auto LOD above') or beyond the "
                                "distance where their error is under a pixel; else decimated meshes (always "
                                "for a retargeted rig)"),
               ('MESH', "Decimated meshes", "Far characters keep their armature and action, with the decimated "
                                            "copy of your meshes"),
               ('INSTANCED', "Instanced poses", "Far characters get no armature or action, one "
                                                "Geometry Nodes object poses a copy of each one's far body per "
                                                "frame from stored library poses (junction blends and foot "
                                                "locks are not shown; not for a retargeted rig)")),
        description="What characters beyond the LOD distance get")
    lod_pose_step: IntProperty(name="Far pose step", default=1, min=1, max=30,
                               description="Instanced poses: a stored pose every n-th library frame (a smaller file "
                                           "and bake; a pose up to n - 1 frames early)")
    lod_ratio: FloatProperty(name="LOD ratio", default=0.1, min=0.01, max=1.0, subtype='FACTOR',
                             description="Share of your meshes' faces the far copy keeps")
    frame_step: IntProperty(name="Frame step", default=1, min=1, max=100,
                            description="Bake every k-th frame (linear in between); shrinks long shots")
    tolerance: FloatProperty(name="Still tolerance", default=1e-5, min=0.0, max=0.1,
                             description="Curves that move less than this get one key (0 = keep all)")
    bake_motion: EnumProperty(
        name="Motion", default='AUTO',
        items=(('AUTO', "By count", "Shared above 'Hero up to' characters, keys per character up to it"),
               ('SHARED', "Shared", "The library's motion stored once; characters as NLA strips of it plus "
                                    "their own root and junction keys (large crowds)"),
               ('HERO', "Hero", "Every bone keyed per character and frame (exact; small crowds, hand edits)")),
        description="How the characters' motion is stored")
    hero_max: IntProperty(name="Hero up to", default=20, min=0, max=10000,
                          description="'By count': crowds of at most this many characters get hero keys")
    shared_tolerance: FloatProperty(name="Shared tolerance", default=0.005, min=0.0, max=0.1, unit='ROTATION',
                                    description="Shared motion: junction corrections and key reduction "
                                                "within this angle at the bone that reaches farthest (a "
                                                "shorter bone: the angle that moves it as far, up to 10x)")
    bake_info: StringProperty(name="Last bake", default="",
                              description="What the last Bake Crowd made and which level of detail it used "
                                          "(what the Auto settings picked)")
    # Overlay
    show_overlay: BoolProperty(name="Overlay", default=False,
                               description="Draw tile grid, entries/exits and connections in the viewport",
                               update=lambda self, context: _overlay_changed(self, context))


classes = (MotionSource, CharacterSetMember, StyleWeight, SceneSettings)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.motion_patches = PointerProperty(type=SceneSettings)


def unregister():
    del bpy.types.Scene.motion_patches
    for c in reversed(classes):
        bpy.utils.unregister_class(c)
