"""Per-character variation the artist's shader can read, deterministic from
the crowd's seed.

Every baked character (its armature object and each mesh object it
deforms) gets the custom property `mp_variation`: a number in [0, 1) from
SplitMix64 of (seed, character index), so the same seed gives the same
crowd colours on every machine and Blender version. A material reads it
with an Attribute node (type Object, name `mp_variation`); the generated
body's material does (a clothing palette, body_mesh.body_material). The
object colour (Object Info > Color, the viewport's Object colour) is set to
the body palette's colour of that value. With several body variants
(body_mesh.body_variants) `variant` picks each character's, from its own
stream. Nothing needs the add-on to render it. The rule itself lives in
motionpatch.variation (shared with the USD export).
"""
from __future__ import annotations

from motionpatch.variation import (  # noqa: F401 (the shared rule)
    BODY_VARIANTS, PALETTE, PROPERTY, member, palette_colour, value, variant)

STYLE_PROPERTY = "mp_style"  # custom property: the character's walking style (Crowd.style_names)


def apply(ob, meshes, seed: int, index: int) -> float:
    """Set character `index`'s variation on its armature object and meshes."""
    v = value(seed, index)
    colour = palette_colour(v) + (1.0,)
    for target in (ob, *meshes):
        target[PROPERTY] = v
        target.color = colour
    return v


def apply_style(ob, meshes, styles, index: int) -> None:
    """Set character `index`'s walking style name (styles[index]) as the
    string property STYLE_PROPERTY on its armature object and meshes; nothing
    when the crowd has no style weights (styles empty)."""
    if not styles:
        return
    for target in (ob, *meshes):
        target[STYLE_PROPERTY] = str(styles[index])

