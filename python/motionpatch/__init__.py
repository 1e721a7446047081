"""MotionPatch: crowds from captured motion on tiled building blocks.

The public Python API. The native core lives in ``motionpatch._core``; if it
is missing the import fails loudly (a broken build must never fall back to a
dummy module).
"""
from ._core import (  # noqa: F401  (re-exported API)
    Cancelled,
    Database,
    MotionPatchError,
    Skeleton,
    __version__,
    database_from_arrays,
    make_skeleton,
    rest_database,
)
from .mocap import (  # noqa: F401
    load_bvh, find_bvh_files, guess_units, read_takes, shared_mocap_dir, sample_mocap_dir, mocap_dir_or_sample,
)
from .mocap_paths import take_files, take_path  # noqa: F401  (a take as x.bvh, plain or .bvh.gz)
from ._core import (  # noqa: F401  (similarity and patch library: simlib)
    CONNECTION_DTYPE,
    LIBRARY_FORMAT_VERSION,
    PORTAL_DTYPE,
    SAMPLE_DTYPE,
    Library,
    LibraryMotion,
    Patch,
    SimilarityIndex,
    default_joint_weights,
    frame_distance,
    library_database,
    load_library,
    merge_libraries,
    save_library,
    similarity,
)

from .retargeting import (  # noqa: F401  (retargeting onto one character skeleton)
    ContactParams,
    Mapping,
    Target,
    auto_mapping,
    find_roles,
    load_retargeted,
    pose_bone_basis,
    retarget,
    target_from_armature,
    target_from_bvh,
    target_from_database,
)
from .tiles import (  # noqa: F401  (square motion tiles: tiles)
    build_report,
    build_tile,
    check_library,
    tile_summary,
)
from .tile_plot import plot_tile  # noqa: F401
from .crowd import Crowd, CrowdResult, crowd_database  # noqa: F401  (crowd runtime: crowd)
from .crowd_layout import Layout, LayoutProp  # noqa: F401
from .styles import library_styles, parse_style_weights  # noqa: F401  (walking styles: runtime Styles)
from . import props  # noqa: F401  (prop patches: props; motionpatch.props.build_patch, suggest_box)

__all__ = [
    "Crowd",
    "CrowdResult",
    "crowd_database",
    "Layout",
    "LayoutProp",
    "library_styles",
    "parse_style_weights",
    "build_report",
    "build_tile",
    "check_library",
    "plot_tile",
    "tile_summary",
    "ContactParams",
    "Mapping",
    "Target",
    "auto_mapping",
    "find_roles",
    "load_retargeted",
    "pose_bone_basis",
    "retarget",
    "target_from_armature",
    "target_from_bvh",
    "target_from_database",
    "Cancelled",
    "Database",
    "MotionPatchError",
    "Skeleton",
    "__version__",
    "database_from_arrays",
    "make_skeleton",
    "rest_database",
    "find_bvh_files",
    "guess_units",
    "load_bvh",
    "read_takes",
    "shared_mocap_dir",
    "sample_mocap_dir",
    "mocap_dir_or_sample",
    "take_files",
    "take_path",
    "CONNECTION_DTYPE",
    "LIBRARY_FORMAT_VERSION",
    "PORTAL_DTYPE",
    "SAMPLE_DTYPE",
    "Library",
    "LibraryMotion",
    "Patch",
    "SimilarityIndex",
    "default_joint_weights",
    "frame_distance",
    "library_database",
    "load_library",
    "merge_libraries",
    "save_library",
    "similarity",
]
