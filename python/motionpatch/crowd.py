"""The crowd runtime: many characters walking a tiled layout on library
connections only (native core: native/runtime/, docs/runtime.md).

    crowd = motionpatch.Crowd(library, layout, characters=100, seed=1)
    result = crowd.simulate(10.0)          # CrowdResult
    result.rotations      # (characters, frames, joints, 4) float32 w, x, y, z
    result.root_positions # (characters, frames, 3) float32, Blender axes, metres

Joint 0's rotation is its WORLD orientation (Blender axes, Z up); every other
joint is local, parent-relative, in the skeleton's own frames exactly as in
LibraryMotion. root_positions is joint 0's world position.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np

from . import _core, pose_math
from ._core import MotionPatchError
from .crowd_layout import Layout
from .styles import parse_style_weights

BEHAVIOURS = ("wander", "goal")
# Bounds checked before the core allocates anything (docs/runtime.md "Limits").
# The runtime's goal size (issue #16: 100,000 planned in real time); spawning
# is linear in characters, the World's tables grow with the layout instead.
MAX_CHARACTERS = 100_000
MAX_SECONDS = 1e6                # per simulate() call
MAX_THREADS = 256
MAX_STEP_FRAMES = (1 << 31) - 1  # frames per step() call
SEED_MAX = (1 << 64) - 1
_INT32_MAX = (1 << 31) - 1


def whole_number(value, name: str, lo: int, hi: int) -> int:
    """`value` as an int in [lo, hi] (an integral float is accepted), else MotionPatchError naming `name`."""
    try:
        v = operator.index(value)
    except TypeError:
        if not (isinstance(value, float) and value.is_integer()):
            raise MotionPatchError(f"{name} must be an integer in [{lo}, {hi}], not {value!r}") from None
        v = int(value)
    if not lo <= v <= hi:
        raise MotionPatchError(f"{name} must be an integer in [{lo}, {hi}], not {value!r}")
    return v


def finite_number(value, name: str, lo: float = 0.0) -> float:
    """`value` as a finite float >= lo, else MotionPatchError naming `name`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MotionPatchError(f"{name} must be a finite number >= {lo:g}, not {value!r}") from None
    if not (math.isfinite(v) and v >= lo):
        raise MotionPatchError(f"{name} must be a finite number >= {lo:g}, not {value!r}")
    return v


TURN_FLOATS = ("position_tolerance", "heading_tolerance", "threshold")
TURN_INTS = ("stride", "min_tail")


def turn_keywords(params: Optional[dict]) -> dict:
    """segment_turn_params {name: value} as the native crowd's segment_turn_<name> keywords (ranges
    are checked natively, runtime/segment_turns.h); MotionPatchError for an unknown name."""
    out = {}
    for name, value in dict(params or {}).items():
        if name in TURN_FLOATS:
            out["segment_turn_" + name] = finite_number(value, f"segment_turn_params[{name!r}]")
        elif name in TURN_INTS:
            out["segment_turn_" + name] = whole_number(value, f"segment_turn_params[{name!r}]", 1, _INT32_MAX)
        else:
            raise MotionPatchError(f"segment_turn_params: unknown name {name!r} (expected one of "
                                   f"{', '.join(TURN_FLOATS + TURN_INTS)})")
    return out


# Named settings of turns inside a segment (docs/runtime.md "Turns inside a segment"): the CLI's
# --segment-turns and the add-on's Crowd panel pick one; "wide" is the tolerance sweep's setting that
# meets issue 15's reaction goal.
SEGMENT_TURN_PRESETS = {
    "off": None,
    "default": {},
    "wide": {"position_tolerance": 0.15, "heading_tolerance": 0.3, "threshold": 0.3, "stride": 2, "min_tail": 4},
}


def segment_turn_preset(name: str, overrides: Optional[dict] = None) -> dict:
    """Crowd keywords (segment_turns, segment_turn_params) of a named setting, `overrides` {name: value}
    on top (for "off" they are refused: nothing to override); MotionPatchError for an unknown name."""
    if name not in SEGMENT_TURN_PRESETS:
        raise MotionPatchError(f"segment turns: unknown setting {name!r} (expected one of "
                               f"{', '.join(SEGMENT_TURN_PRESETS)})")
    preset = SEGMENT_TURN_PRESETS[name]
    if preset is None:
        if overrides:
            raise MotionPatchError("segment turns: parameters given with the setting 'off' (pick 'default' or 'wide')")
        return {"segment_turns": False, "segment_turn_params": None}
    params = dict(preset, **dict(overrides or {}))
    turn_keywords(params)  # unknown names and bad values fail here, before any crowd
    return {"segment_turns": True, "segment_turn_params": params}


def available_memory() -> int:
    """Bytes this machine can still give (MemAvailable; total RAM where /proc is missing)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    import os
    return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))


def check_pose_memory(characters: int, frames: int, joints: int, what: str = "step") -> int:
    """Bytes the pose arrays of `frames` frames need; MotionPatchError when this machine has not got them."""
    need = int(characters) * int(frames) * (int(joints) * 4 + 3) * 4  # float32 rotations + root positions
    have = available_memory()
    if need > have:
        raise MotionPatchError(
            f"{what}: the poses of {characters} characters x {frames} frames x {joints} joints need {need} bytes "
            f"({need / 2**30:.1f} GiB) but {have / 2**30:.1f} GiB are available: use fewer characters or seconds, "
            "step() in shorter pieces, or poses=False for statistics only")
    return need


def pose_subset(poses_for, characters: int) -> np.ndarray:
    """step(poses_for=...) as a (rows,) int32 array of distinct character indices."""
    try:
        ks = np.asarray(poses_for)
    except Exception:  # noqa: BLE001 - any object NumPy cannot read is the caller's error
        ks = None
    if ks is None or ks.ndim != 1 or not (ks.size == 0 or np.issubdtype(ks.dtype, np.integer)):
        raise MotionPatchError("poses_for must be a 1-D sequence of character indices (integers), "
                               f"not {type(poses_for).__name__}")
    ks = ks.astype(np.int64)
    bad = np.flatnonzero((ks < 0) | (ks >= characters))
    if bad.size:
        raise MotionPatchError(f"poses_for[{int(bad[0])}] = {int(ks[bad[0]])} is not a character "
                               f"(indices 0 to {characters - 1})")
    if np.unique(ks).size != ks.size:
        raise MotionPatchError("poses_for lists a character more than once (each character once)")
    return ks.astype(np.int32)


@dataclass
class CrowdResult:
    """Output of Crowd.step / Crowd.simulate (arrays may be None when poses=False)."""
    rotations: Optional[np.ndarray]       # (characters, frames, joints, 4) float32 wxyz
    root_positions: Optional[np.ndarray]  # (characters, frames, 3) float32
    fps: float
    joint_names: list
    parents: np.ndarray                   # (joints,) int32, -1 for the root
    offsets: np.ndarray                   # (joints, 3) float32 rest offsets [m], skeleton frames
    stats: dict
    start_frame: int = 0                  # crowd frame of the first output frame
    frames: int = 0
    posed: Optional[np.ndarray] = None    # step(poses_for=...): (rows,) int32 character of each row; None = row k is character k
    styles: Optional[np.ndarray] = None   # (rows,) int32 style of each row (index into style_names); None = no weights
    style_names: list = field(default_factory=list)  # the crowd's walking styles ([] without style weights)

    def row_style_names(self) -> Optional[list]:
        """Per output row its walking style's name (None without style weights)."""
        if self.styles is None:
            return None
        return [self.style_names[int(i)] for i in self.styles]

    @property
    def characters(self) -> int:
        return int(self.stats.get("characters", 0))

    def save_npz(self, path) -> None:
        from .crowd_export import save_npz
        save_npz(self, path)

    def save_usd(self, path, *, seed: int = 0, progress=None, instance_bodies: bool = True) -> dict:
        """Write the poses as a UsdSkel stage (motionpatch.usd_export; needs
        motionpatch[usd]); `seed` = the crowd's seed, for the bake's variation."""
        from .usd_export import save_result
        return save_result(self, path, seed=seed, progress=progress, instance_bodies=instance_bodies)

    def joint_positions(self, joint: int) -> np.ndarray:
        """(characters, frames, 3) world positions of `joint` [m]: the chain
        from joint 0 down to it (rest offsets as translations). With the
        skeleton's pelvis (library.motion.skeleton.pelvis) this is the
        character's body path, which plots draw."""
        if self.rotations is None or self.root_positions is None:
            raise MotionPatchError("joint_positions: the result has no poses (simulate with poses=True)")
        if not 0 <= joint < len(self.parents):
            raise MotionPatchError(f"joint_positions: joint {joint} is not in 0..{len(self.parents) - 1}")
        chain = []
        j = int(joint)
        while j > 0:
            chain.insert(0, j)
            j = int(self.parents[j])
        rot = self.rotations[:, :, 0].astype(np.float64)
        pos = self.root_positions.astype(np.float64)
        for j in chain:
            pos = pos + pose_math.qrotate(rot, np.asarray(self.offsets[j], np.float64))
            rot = pose_math.qmul(rot, self.rotations[:, :, j].astype(np.float64))
        return pos


class Crowd:
    """A crowd on a layout. Same seed -> bit-identical output (whatever `threads`).

    library: motionpatch.Library. layout: motionpatch.Layout.
    characters: >= 1. seed: any non-negative integer.
    avoidance_radius: [m] keep roots (pelvis ground points) this far apart
      wherever another connection allows it; 0 switches avoidance off.
    behaviour: "wander" or "goal" (goal=(i, j), a walkable cell).
    spawn_cells: list of (i, j); character k starts in spawn_cells[k % len]
      (an entry None: that character starts anywhere, as with no list;
      motionpatch.spawn_share.start_cells makes one for a share of a crowd).
    blend_halflife: [s] half-life of the offset that smooths junctions and
      jumps (0 = no smoothing). measure: junction/foot-sliding statistics.
    foot_lock: hold each planted foot at its world position during the
      played frames' contacts by two-bone leg IK (default on; False plays the
      blended motion unchanged). foot_lock_release: [s] fade back after a contact.
      foot_lock_start_speed: [leg lengths/s, 0..100] a lock starts only where
      the shown ankle moves slower than this (0 = at once; docs/runtime.md).
    threads: synthesis threads (planning is sequential).
    stay_seconds: [s] in a seat/box patch a character picks the connection
      whose duration is closest to this x a random factor in [0.5, 1.5)
      (0 = any). prop_attraction: [tile connections, 0..8] how near a free
      prop a wandering character decides (with the prop's use_probability)
      whether to head for it. The layout's props are joined to the floor on construction
      (props connect; `connect` = ConnectParams fields such as
      pose_threshold, docs/props.md) and played like tiles; see prop_stats().
      connect_cache: a `_core.props.ConnectCache` to keep the floor tile
      indexes in between crowds and calls (default: the crowd's own).
    segment_turns: a character may leave its tile connection mid-way for
      another of the same tile (frame pairs within the similarity threshold,
      blended like a junction) when a repaint, the goal or avoidance calls
      for it; False plays exactly as without turns (docs/runtime.md "Turns
      inside a segment").
    segment_turn_params: {name: value} overriding where turns may be
      (position_tolerance [m], heading_tolerance [rad], threshold [weighted
      rad], stride and min_tail [frames]; runtime/segment_turns.h); None =
      the defaults.
    style_weights: {style: weight} or "feminine=1,masculine=2": each
      character keeps one walking style, drawn by weight from the seed, and
      plays that style's tile in every cell of its type (motionpatch.styles,
      docs/runtime.md "Styles"); None = everybody plays the layout's tiles.
    """

    def __init__(self, library, layout: Layout, characters: int = 10, seed: int = 0, avoidance_radius: float = 0.4,
                 behaviour: str = "wander", goal: Optional[Tuple[int, int]] = None,
                 spawn_cells: Optional[Sequence[Tuple[int, int]]] = None, *, blend_halflife: float = 0.07,
                 measure: bool = True, threads: int = 1, goal_detour: int = 1, avoid_stride: int = 2,
                 encounter_radius: Optional[float] = None, contact_height: float = 0.03, contact_speed: float = 1.0,
                 stay_seconds: float = 3.0, prop_attraction: int = 4, connect: Optional[dict] = None,
                 connect_cache=None, foot_lock: bool = True, foot_lock_release: float = 0.15,
                 foot_lock_start_speed: float = 1.0, style_weights=None, segment_turns: bool = False,
                 segment_turn_params: Optional[dict] = None):
        if not isinstance(layout, Layout):
            raise MotionPatchError("layout must be a motionpatch.Layout")
        if behaviour not in BEHAVIOURS:
            raise MotionPatchError(f"behaviour must be 'wander' or 'goal', not {behaviour!r}")
        if behaviour == "goal" and goal is None:
            raise MotionPatchError("behaviour 'goal' needs goal=(i, j)")
        characters = whole_number(characters, "characters", 1, MAX_CHARACTERS)
        seed = whole_number(seed, "seed", 0, SEED_MAX)
        threads = whole_number(threads, "threads", 1, MAX_THREADS)
        goal_detour, avoid_stride, prop_attraction = (whole_number(v, n, 0, _INT32_MAX) for v, n in (
            (goal_detour, "goal_detour"), (avoid_stride, "avoid_stride"), (prop_attraction, "prop_attraction")))
        avoidance_radius, blend_halflife, stay_seconds, contact_height, contact_speed = (
            finite_number(v, n) for v, n in ((avoidance_radius, "avoidance_radius"), (blend_halflife, "blend_halflife"),
                                             (stay_seconds, "stay_seconds"), (contact_height, "contact_height"),
                                             (contact_speed, "contact_speed")))
        if encounter_radius is not None:
            encounter_radius = finite_number(encounter_radius, "encounter_radius")
        foot_lock_release = finite_number(foot_lock_release, "foot_lock_release")
        foot_lock_start_speed = finite_number(foot_lock_start_speed, "foot_lock_start_speed")
        styles = parse_style_weights(style_weights)
        turn_params = turn_keywords(segment_turn_params)
        self.library = library
        self.layout = layout
        patches = layout.resolve_tiles(library)
        used = [int(p) for p in np.unique(patches[patches >= 0])]  # (vectorised: millions of cells)
        if layout.cell_size is not None:
            for p in used:
                size = library.patch(p).size[0]
                if not abs(size - float(layout.cell_size)) <= 1e-4:  # (NaN is refused too)
                    raise MotionPatchError(f"layout: cell size {layout.cell_size} m differs from tile "
                                           f"'{library.patch(p).name}' ({size} m)")
        w = layout.width

        def cell_index(c, what: str) -> int:
            if len(c) != 2:
                raise MotionPatchError(f"{what} must be a cell (i, j)")
            i, j = int(c[0]), int(c[1])
            if not (0 <= i < w and 0 <= j < layout.height):
                raise MotionPatchError(f"{what} ({i}, {j}) is outside the {w} x {layout.height} layout: goal unreachable"
                                       if what == "goal" else f"{what} ({i}, {j}) is outside the {w} x {layout.height} layout")
            return j * w + i

        goal_cell = cell_index(goal, "goal") if goal is not None else -1
        spawn = [-1 if c is None else cell_index(c, "spawn cell") for c in (spawn_cells or [])]  # -1: anywhere
        self._core = _core.CrowdCore(
            library, layout.types, patches, layout.origin[0], layout.origin[1], layout.resolve_props(library),
            dict(connect or {}), connect_cache, characters=int(characters), seed=int(seed),
            avoidance_radius=float(avoidance_radius),
            encounter_radius=-1.0 if encounter_radius is None else float(encounter_radius), behaviour=behaviour,
            goal_cell=goal_cell, spawn_cells=spawn, goal_detour=int(goal_detour), avoid_stride=int(avoid_stride),
            blend_halflife=float(blend_halflife), measure=bool(measure), threads=int(threads),
            contact_height=float(contact_height), contact_speed=float(contact_speed),
            stay_seconds=float(stay_seconds), prop_attraction=int(prop_attraction), foot_lock=bool(foot_lock),
            foot_lock_release=float(foot_lock_release),
            foot_lock_start_speed=float(foot_lock_start_speed), style_weights=styles,
            segment_turns=bool(segment_turns), **turn_params)
        self.style_names = list(self._core.style_names)  # [] without style weights
        self.segment_turns = bool(segment_turns)
        self.segment_turn_params = dict(segment_turn_params or {})  # as given: the overrides of the defaults
        motion = library.motion
        self.fps = float(motion.fps)
        self.joint_names = list(motion.joint_names)
        self.parents = np.asarray(motion.parents, np.int32)
        self.offsets = np.asarray(motion.skeleton.offsets, np.float32)
        self.characters = int(characters)
        self.joints = len(self.joint_names)

    # ---- control ---------------------------------------------------------
    def repaint(self, i: int, j: int, cell_type: str, tile: Optional[str] = None) -> None:
        """Repaint cell (i, j) while the crowd runs. Characters inside a segment
        finish it and re-plan; a cell emptied under a character stays as
        forbidden until vacated. Raises (and changes nothing) if the new layout
        needs a tile kind the library cannot serve or the goal gets cut off."""
        patch = -1
        if tile is not None:
            # The whole layout with the cell repainted: a transition named by pair takes its neighbours' turn.
            probe = Layout(self.layout.types.copy(), origin=self.layout.origin, tile=self.layout.tile,
                           tiles=self.layout.tiles)
            probe.set_cell(int(i), int(j), cell_type if cell_type != "empty" else "walkable", tile)
            patch = int(probe.resolve_tiles(self.library)[int(j), int(i)])
        self._core.repaint(int(i), int(j), cell_type, patch)
        self.layout.set_cell(int(i), int(j), cell_type, tile)

    def move_prop(self, prop, x: float, y: float, yaw: Optional[float] = None) -> None:
        """Move a layout prop (its name or index) to (x, y) [m], yaw [rad]
        (None keeps it) and re-connect it. Characters inside finish there;
        raises (and changes nothing) if it cannot be connected there."""
        names = [p.name for p in self.layout.props]
        if isinstance(prop, str):
            if prop not in names:
                raise MotionPatchError(f"move_prop: no prop named {prop!r} (the layout has {names})")
            index = names.index(prop)
        else:
            index = int(prop)
            if not 0 <= index < len(names):
                raise MotionPatchError(f"move_prop: prop index {index} out of range (the layout has {len(names)})")
        entry = self.layout.props[index]
        new_yaw = entry.yaw if yaw is None else float(yaw)
        self._core.move_prop(index, float(x), float(y), new_yaw)
        entry.x, entry.y, entry.yaw = float(x), float(y), new_yaw

    def prop_stats(self) -> list:
        """Per layout prop: uses (bridges in taken), patch_connections,
        crossings_forward/backward (rows), full (a bridge was on offer but the
        prop was full), max_inside, inside now, bridges_in/out, blocked."""
        return self._core.prop_stats()

    def prop_parts(self) -> list:
        """Per layout prop: its placed parts (patch name, x, y, yaw of the patch
        frame's origin = min corner [m, m, rad], size x, size y [m])."""
        return self._core.prop_parts()

    def segment_kinds(self) -> np.ndarray:
        """(characters,) what each plays now: 0 tile, 1 bridge in, 2 prop patch, 3 bridge out."""
        return self._core.segment_kinds()

    def set_goal(self, goal: Tuple[int, int]) -> None:
        self._core.set_goal(int(goal[1]) * self.layout.width + int(goal[0]))

    @property
    def frame(self) -> int:
        return int(self._core.frame)

    @property
    def stats(self) -> dict:
        """Cumulative statistics since construction (see docs/runtime.md)."""
        s = self._core.stats()
        s["bytes_per_character"] = int(self._core.bytes_per_character)
        s["world_table_bytes"] = int(self._core.world_table_bytes)
        if self.style_names:
            counts = np.bincount(self.character_styles(), minlength=len(self.style_names))
            s["styles"] = {name: int(n) for name, n in zip(self.style_names, counts)}
            # per style: "joined" (uses the props) or "obstacles" (walks round them), blocked connections
            style_props = self._core.style_props()
            if any(v["props"] != "none" for v in style_props.values()):
                s["style_props"] = style_props
        return s

    def character_cells(self) -> np.ndarray:
        """(characters, 2) cell (i, j) each character's current segment is in."""
        c = self._core.character_cells()
        return np.stack([c % self.layout.width, c // self.layout.width], axis=1)

    def character_styles(self) -> np.ndarray:
        """(characters,) int32: each character's style, an index into style_names (0 without style weights)."""
        return self._core.character_styles()

    def row_styles(self, posed: Optional[np.ndarray] = None) -> Optional[np.ndarray]:
        """(rows,) int32 style index of each output row (row k = character k,
        or posed[k]); None without style weights (CrowdResult.styles)."""
        if not self.style_names:
            return None
        every = self.character_styles().astype(np.int32)
        return every if posed is None else every[np.asarray(posed, np.int64)]

    def cell_state(self) -> np.ndarray:
        """(height, width, 3) int32: requested type, effective type, open-side mask (bit 0 S, 1 E, 2 N, 3 W)."""
        return self._core.cell_state()

    # ---- stepping --------------------------------------------------------
    def step(self, frames: int, *, poses: bool = True, rotations: Optional[np.ndarray] = None,
             root_positions: Optional[np.ndarray] = None, poses_for=None) -> CrowdResult:
        """Advance `frames` output frames. Pass caller-owned float32 C-contiguous
        buffers to reuse memory, or poses=False for statistics only.

        poses_for: indices of the characters to pose (e.g. those in view);
        row r of the arrays is character poses_for[r] (result.posed). All
        characters are planned either way. A character posed in every step so
        far gets exactly the poses of an everybody run; one left out of a step
        restarts its blending and starts from its source pose when next posed."""
        frames = whole_number(frames, "frames", 0, MAX_STEP_FRAMES)
        posed = None if poses_for is None else pose_subset(poses_for, self.characters)
        n, J = (self.characters if posed is None else len(posed)), self.joints
        if poses:
            if rotations is None or root_positions is None:
                check_pose_memory(n, frames, J)
            if rotations is None:
                rotations = np.empty((n, frames, J, 4), np.float32)
            if root_positions is None:
                root_positions = np.empty((n, frames, 3), np.float32)
        start = self.frame
        self._core.step(frames, rotations, root_positions, None if posed is None else posed.tolist())
        return CrowdResult(rotations, root_positions, self.fps, self.joint_names, self.parents, self.offsets,
                           self.stats, start_frame=start, frames=frames, posed=posed, styles=self.row_styles(posed),
                           style_names=list(self.style_names))

    def simulate(self, seconds: float, *, poses: bool = True, poses_for=None) -> CrowdResult:
        """step() for round(seconds * fps) frames (poses_for as there)."""
        seconds = finite_number(seconds, "seconds")
        if seconds > MAX_SECONDS:
            raise MotionPatchError(f"seconds must be at most {MAX_SECONDS:g} per simulate() call, not {seconds:g}")
        return self.step(int(round(seconds * self.fps)), poses=poses, poses_for=poses_for)

    def __repr__(self) -> str:
        return f"<Crowd {self.characters} characters on {self.layout!r}, frame {self.frame}>"


def layout_random_walk(library, layout: Layout, transitions: int = 1000000, seed: int = 1,
                       connect: Optional[dict] = None, connect_cache=None) -> dict:
    """Random walk over a layout's whole graph (tile connections, bridges,
    prop patches) without synthesis: counts of dead ends (must be 0), moves
    per kind, transitions per patch and per prop, row crossings per direction
    (docs/runtime.md "Layout random walk"). connect_cache: as for Crowd."""
    if not isinstance(layout, Layout):
        raise MotionPatchError("layout must be a motionpatch.Layout")
    transitions = whole_number(transitions, "transitions", 0, 1 << 62)
    seed = whole_number(seed, "seed", 0, SEED_MAX)
    return _core.layout_random_walk(library, layout.types, layout.resolve_tiles(library), layout.origin[0],
                                    layout.origin[1], layout.resolve_props(library), int(transitions), int(seed),
                                    dict(connect or {}), connect_cache)


def parse_connect_options(items) -> dict:
    """["pose_threshold=0.5", ...] (CLI --connect KEY=VALUE) -> {"pose_threshold": 0.5, ...}."""
    out: dict = {}
    for item in items or []:
        key, sep, value = str(item).partition("=")
        if not sep or not key:
            raise MotionPatchError(f"--connect takes KEY=VALUE (a ConnectParams field), not {item!r}")
        if key == "pose_metric":
            out[key] = value
            continue
        try:
            out[key] = int(value) if key in ("max_bridges_per_portal", "widen_steps", "motion_search_below",
                                                "motion_candidates", "threads") else float(value)
        except ValueError:
            raise MotionPatchError(f"--connect {key}: {value!r} is not a number") from None
    return out


def crowd_database(rotations, root_positions, fps: float, skeleton: _core.Skeleton) -> _core.Database:
    """Crowd output (characters x frames x joints x 4 rotations, characters x
    frames x 3 root positions, Blender axes, as CrowdResult) as a Database
    on the library skeleton `skeleton`, one take per character, in file axes:
    root rotation G^-1 Q, root translation G^-1 p, the other joints at their
    rest offsets (G = Y_UP_TO_Z_UP). Lets crowds be retargeted and written as BVH."""
    rot = np.array(rotations, dtype=np.float64)
    if rot.ndim != 4 or rot.shape[2:] != (len(skeleton.joint_names), 4):
        raise MotionPatchError(f"crowd_database: rotations must be characters x frames x {len(skeleton.joint_names)}"
                               f" x 4, got {rot.shape}")
    C, F, J, _ = rot.shape
    roots = np.asarray(root_positions, dtype=np.float64)
    if roots.shape != (C, F, 3):
        raise MotionPatchError(f"crowd_database: root_positions must be {C} x {F} x 3, got {roots.shape}")
    g_inv = pose_math.quat_from_matrix(pose_math.Y_UP_TO_Z_UP.T)
    rot[..., 0, :] = pose_math.qmul(g_inv, rot[..., 0, :])
    trans = np.broadcast_to(np.asarray(skeleton.offsets, dtype=np.float64), (C, F, J, 3)).copy()
    trans[..., 0, :] = roots @ pose_math.Y_UP_TO_Z_UP  # G^-1 p = G^T p
    takes = [(f"character {c}", F) for c in range(C)]
    return _core.database_from_arrays(skeleton, rot.reshape(C * F, J, 4), trans.reshape(C * F, J, 3), float(fps),
                                      takes)

