"""Walking styles as variation (docs/runtime.md "Styles"): floor tiles that
share a motion type are its styles ("walk-feminine" of type "walk" is style
"feminine", a tile named as its type is "default"); each crowd character
keeps one style, drawn by weight from the seed, and plays its style's tile in
every cell of that type. The rule and the drawing live in the C++ core
(native/runtime/crowd_styles.h); this module parses and lists."""
from __future__ import annotations

import math
from typing import Mapping, Optional, Union

from . import _core
from ._core import MotionPatchError

StyleWeights = Union[None, str, Mapping[str, float]]


def library_styles(library) -> list:
    """The styles of the library's floor tiles, in patch order."""
    return list(_core.library_styles(library))


def parse_style_weights(weights: StyleWeights) -> Optional[dict]:
    """{style: weight} (order kept) from a mapping or "feminine=1,masculine=2";
    None or "" for none. Numbers are checked here (finite, >= 0: the error names
    the key); style names and the all-zero case against the library by the core."""
    if weights is None:
        return None
    if isinstance(weights, str):
        items = []
        for part in (p.strip() for p in weights.split(",")):
            if not part:
                continue
            name, sep, value = part.partition("=")
            if not sep or not name.strip():
                raise MotionPatchError(f"style weights: {part!r} is not STYLE=WEIGHT "
                                       f"(e.g. --style-weights feminine=1,masculine=2)")
            items.append((name.strip(), value.strip()))
        if not items:
            return None
    elif isinstance(weights, Mapping):
        items = list(weights.items())
    else:
        raise MotionPatchError("style_weights must be a mapping {style: weight} or 'STYLE=WEIGHT,...'")
    out: dict = {}
    for name, value in items:
        if not isinstance(name, str) or not name:
            raise MotionPatchError(f"style weights: style names are non-empty strings, not {name!r}")
        if name in out:
            raise MotionPatchError(f"style weights: style {name!r} is given twice (once each)")
        try:
            w = float(value)
        except (TypeError, ValueError):
            raise MotionPatchError(f"style weights: the weight of {name!r} must be a number, not {value!r}") from None
        if not math.isfinite(w) or w < 0:
            raise MotionPatchError(f"style weights: the weight of {name!r} must be a finite number >= 0, not {value!r}")
        out[name] = w
    return out
