"""Takes for a library: every file in metres with its units guessed (or the
given scale), one frame rate, one skeleton. Takes of other skeletons are
retargeted onto the first take's character (or `to`) without being asked."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Iterable, Optional, Union

from . import _core
from .mocap import read_takes, unit_record

PathLike = Union[str, os.PathLike]


@dataclass
class LibraryTakes:
    """database: all takes at one rate on one skeleton, metres. units: the
    guess dict per file (mocap.read_takes). retarget: None, or what a build
    report records about the retarget (target, target joints, per source
    skeleton its mapping and leg ratio)."""
    database: _core.Database
    units: list
    retarget: Optional[dict]

    def report(self) -> dict:
        """Fields for a library's build_info: "units" and, if any, "retarget"."""
        out = {"units": unit_record(self.units)}
        if self.retarget is not None:
            out["retarget"] = self.retarget
        return out


def _topology(db: _core.Database) -> tuple:
    return tuple(db.joint_names), tuple(int(p) for p in db.parents), tuple(map(tuple, db.skeleton.channels))


def _resampled(db: _core.Database, fps: float) -> _core.Database:
    return db if _core.same_frame_rate(db.fps, fps) else db.resample(fps)


def load_library_takes(paths: Union[PathLike, Iterable[PathLike]], *, scale: Optional[float] = None,
                       position_mode: Optional[str] = None, fps: float = 30.0, to=None, mapping=None,
                       foot_ik: bool = False) -> LibraryTakes:
    """Load BVH files/folders for a library at `fps` (see the module doc).
    to: a retarget target (BVH path, retargeting.Target, Database) every take
    is retargeted onto; None keeps the first take's skeleton and retargets
    only the others. mapping: retargeting.Mapping (or its JSON path)."""
    if not fps or fps <= 0:
        raise _core.MotionPatchError(f"fps must be > 0, not {fps}")
    reads = read_takes(paths, scale=scale, position_mode=position_mode)
    units = [g for _, g in reads]
    first = _topology(reads[0][0])
    if to is None and all(_topology(db) == first for db, _ in reads):
        if mapping is not None:
            raise _core.MotionPatchError("a joint mapping needs a retarget: every take already plays one skeleton "
                                         "(give a target with --to to retarget anyway)")
        db = _resampled(reads[0][0], fps)
        for other, _ in reads[1:]:
            db.append(_resampled(other, fps))
        return LibraryTakes(db, units, None)
    return _retargeted(reads, units, fps, to, mapping, foot_ik)


def _retargeted(reads, units, fps, to, mapping, foot_ik) -> LibraryTakes:
    from . import retargeting as rt

    if isinstance(mapping, (str, os.PathLike)):
        mapping = rt.Mapping.load(mapping)
    first = _topology(reads[0][0])
    if to is None:  # the first take's character; its own takes stay as they are
        target = rt.target_from_database(reads[0][0], name=units[0]["source"])
        kept = [(db, g) for db, g in reads if _topology(db) == first]
        others = [(db, g) for db, g in reads if _topology(db) != first]
        target_name = f"{units[0]['source']} (first take's skeleton)"
    else:
        target, kept, others = rt.as_target(to), [], reads
        target_name = str(to) if isinstance(to, (str, os.PathLike)) else getattr(target, "name", "") or "target"
    parts = [_resampled(db, fps) for db, _ in kept]
    moved, reports = rt.retarget_groups(rt.skeleton_groups(others), target, mapping, fps=fps, foot_ik=foot_ik)
    parts.append(moved)
    out = parts[0]
    for p in parts[1:]:
        out.append(p)
    record = {"target": target_name, "target_joints": list(target.joint_names),
              "target_scale": float(getattr(target, "unit_scale", 1.0)),
              "sources": [json.loads(r.to_json()) for r in reports]}
    return LibraryTakes(out, units, record)
