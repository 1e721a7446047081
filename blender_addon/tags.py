"""Marks on the data-blocks the add-on creates, so it only ever replaces or
deletes its own data (never the user's objects, actions or meshes)."""
from __future__ import annotations

#: Custom property set on every ID the bake or the layout tools create.
GENERATED = "motion_patches_generated"
#: Custom property on objects marking a patch region box.
PATCH_BOX = "motion_patches_box"
#: Custom property on the tile grid object.
TILE_GRID = "motion_patches_grid"
#: Custom property on the tile grid object: JSON list of the tile names its cells were painted with.
TILE_NAMES = "motion_patches_tile_names"


def tag(idblock, kind: str = "bake") -> None:
    idblock[GENERATED] = kind


def is_generated(idblock, kind: str | None = None) -> bool:
    value = idblock.get(GENERATED) if hasattr(idblock, "get") else None
    return value is not None and (kind is None or value == kind)
