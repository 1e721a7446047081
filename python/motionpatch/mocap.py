"""Loading motion capture: files, lists of files and folders."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Union

from . import _core, bvh_gzip, mocap_paths

PathLike = Union[str, os.PathLike]

MOCAP_ENV = mocap_paths.MOCAP_ENV


def shared_mocap_dir() -> Path:
    """The full mocap folder: $MOTIONPATCH_MOCAP, else ../shared/mocap beside
    the repository root (never the current directory; see mocap_paths). The
    folder may be missing: check ``is_dir()``. Raises MotionPatchError when
    no folder can be named (an installed package with no source checkout and
    the variable unset)."""
    found = mocap_paths.shared_mocap_dir()
    if found is None:
        raise _core.MotionPatchError(f"no mocap folder configured: set {MOCAP_ENV} to the full mocap set "
                                     "(scripts/get_mocap fetches it)")
    return found


def sample_mocap_dir() -> Path | None:
    """The repository's embedded sample (data/sample), or None without a checkout."""
    return mocap_paths.sample_mocap_dir()


def mocap_dir_or_sample() -> tuple[Path, str]:
    """(folder, "full" or "sample"): the full set when present, else the
    embedded sample (same layout). Raises MotionPatchError saying what to do
    when neither exists."""
    found = mocap_paths.choose_mocap()
    if found is None:
        raise _core.MotionPatchError(mocap_paths.missing_mocap_message())
    return found


def find_bvh_files(paths: Union[PathLike, Iterable[PathLike]]) -> list[str]:
    """Expand files and folders (searched recursively, sorted) into BVH paths
    (`.bvh` and gzip-compressed `.bvh.gz`)."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[str] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(str(f) for f in p.rglob("*") if bvh_gzip.is_bvh_name(f.name) and f.is_file())
            if not found:
                raise _core.MotionPatchError(f"{p}: folder contains no .bvh files (nor .bvh.gz)")
            out.extend(found)
        elif p.is_file():
            out.append(str(p))
        else:
            raise _core.MotionPatchError(f"{p}: no such file or folder")
    if not out:
        raise _core.MotionPatchError("no BVH files given")
    return out


def load_bvh(
    paths: Union[PathLike, Iterable[PathLike]],
    scale: float = 1.0,
    position_mode: str = "replace",
    fps: float | None = None,
) -> _core.Database:
    """Load one BVH file, a list of files, or folders, as one database.

    scale: multiplies every length. The default 1.0 keeps the file's own units,
        as Blender's importer does; ``scale=0.01`` turns centimetres into metres.
    position_mode: "replace" (Blender's rule: position channels replace OFFSET)
        or "add" (channels added to OFFSET; iClone CC conversions need it).
    fps: resample every take to this frame rate before joining (e.g. 30).
    Files named `.bvh.gz` are gzip-compressed BVH (bvh_gzip).
    """
    files = find_bvh_files(paths)
    if any(bvh_gzip.is_compressed(f) for f in files):
        return bvh_gzip.load_files(files, scale, position_mode, fps)
    if len(files) == 1 and fps is None:
        return _core.read_bvh(files[0], scale=scale, position_mode=position_mode)
    return _core.load_bvh_files(files, scale=scale, position_mode=position_mode, target_fps=fps or 0.0)


def read_takes(paths: Union[PathLike, Iterable[PathLike]], scale: float | None = None,
               position_mode: str | None = None) -> list:
    """[(Database, guess)] per BVH file, each in metres, +Y up, with its
    position rule: the core's one guesser (docs/conventions.md, "Guessing
    units") decides what is not given. An explicit `scale` (metres per file
    unit) always wins; guess["scale"] is the one used, guess["evidence"] why."""
    mode = position_mode or "auto"
    files = find_bvh_files(paths)
    if any(bvh_gzip.is_compressed(f) for f in files):
        return bvh_gzip.read_takes(files, scale, mode)
    return [(db, dict(g)) for db, g in _core.read_bvh_units(files, scale or 0.0, mode)]


def guess_units(path: PathLike) -> dict:
    """The guess for one BVH file (scale, unit, up, position_mode, evidence)."""
    return read_takes(path)[0][1]


def unit_record(guesses: Iterable[dict]) -> list:
    """Per file: the scale used, how it was found and the evidence (for build reports)."""
    return [{"file": g["source"], "scale": g["scale"], "unit": g["unit"], "estimate": g["estimate"],
             "up": g["up"], "position_mode": g["position_mode"], "description": g["description"],
             "evidence": g["evidence"]} for g in guesses]


def describe_units(records: Iterable[dict]) -> str:
    """One line per distinct guess in a unit_record list: "units of walk.bvh
    and 12 more: 0.01 m per unit (cm) from leg length ..."."""
    records = list(records)
    key = lambda r: (r["scale"], r["unit"], r["position_mode"], r["up"])  # noqa: E731
    lines, seen = [], set()
    for r in records:
        if key(r) in seen:
            continue
        seen.add(key(r))
        same = sum(1 for o in records if key(o) == key(r))
        where = os.path.basename(r["file"]) + (f" and {same - 1} more" if same > 1 else "")
        lines.append(f"units of {where}: {r['description']}")
    return "\n".join(lines)
