"""Per-character variation, deterministic from the crowd's seed: the one rule
the Blender bake (blender_addon/variation.py) and the USD export
(motionpatch.usd_export) share, so a crowd gets the same colours and body
variants in Blender and in any USD tool.

A character's variation value is a number in [0, 1) from SplitMix64 of
(seed, character index): the same seed gives the same crowd colours on every
machine. Its clothing colour is the palette entry of that value; with several
body variants, `variant` picks each character's from its own stream, and
with a character set `member` picks its armature from another.
"""
from __future__ import annotations

#: Name of the variation value on baked objects (custom property) and in USD (primvar).
PROPERTY = "mp_variation"

#: Clothing colours (linear RGB) the generated body picks from by variation value.
PALETTE = ((0.8, 0.15, 0.1), (0.1, 0.3, 0.75), (0.85, 0.7, 0.15), (0.2, 0.55, 0.3),
           (0.9, 0.9, 0.88), (0.35, 0.2, 0.5), (0.1, 0.1, 0.12))

#: The generated body's variants: (name, girth); characters get one each (`variant`).
BODY_VARIANTS = (("MP Body", 1.0), ("MP Body broad", 1.3))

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
