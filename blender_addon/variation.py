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
stream. Nothing needs the add-on to render it.
"""
from __future__ import annotations

#: Custom property holding the character's variation value.
PROPERTY = "mp_variation"

#: Clothing colours (linear RGB) the generated body picks from by variation value.
PALETTE = ((0.8, 0.15, 0.1), (0.1, 0.3, 0.75), (0.85, 0.7, 0.15), (0.2, 0.55, 0.3),
           (0.9, 0.9, 0.88), (0.35, 0.2, 0.5), (0.1, 0.1, 0.12))

_MASK = (1 << 64) - 1


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def value(seed: int, index: int) -> float:
    """Character `index`'s variation in [0, 1) for crowd seed `seed`."""
    h = _splitmix64(_splitmix64(int(seed) & _MASK) ^ (int(index) & _MASK))
    return (h >> 11) / float(1 << 53)


def variant(seed: int, index: int, count: int) -> int:
    """Which of `count` character variants character `index` gets (its own
    SplitMix64 stream, independent of the colour value)."""
    if count <= 1:
        return 0
    return min(int(value(seed ^ 0x5641524941, index) * count), count - 1)


def palette_colour(v: float) -> tuple:
    return PALETTE[min(int(v * len(PALETTE)), len(PALETTE) - 1)]


def apply(ob, meshes, seed: int, index: int) -> float:
    """Set character `index`'s variation on its armature object and meshes."""
    v = value(seed, index)
    colour = palette_colour(v) + (1.0,)
    for target in (ob, *meshes):
        target[PROPERTY] = v
        target.color = colour
    return v


def member(seed: int, index: int, weights) -> int:
    """Which member of a character set character `index` gets: weighted by
    `weights` (>= 0, not all 0), from its own SplitMix64 stream (independent
    of the colour value and of the body variant)."""
    total = float(sum(weights))
    if not total > 0:
        raise ValueError("the character set's weights are all 0: give at least one armature a weight above 0")
    x = value(seed ^ 0x534554, index) * total
    for k, w in enumerate(weights):
        x -= w
        if x < 0 and w > 0:
            return k
    return max(k for k, w in enumerate(weights) if w > 0)
