"""Where motion capture is found: the full shared set, else the embedded sample.

Standard library only and no package imports, so scripts can load this file
before motionpatch is built (scripts/shot.py --check-data, run by
scripts/run_main before it builds anything).

Order, never relative to the current directory:
1. ``$MOTIONPATCH_MOCAP`` when set (it is then the only full-set candidate);
2. ``../shared/mocap`` beside the repository root;
3. the embedded sample ``data/sample/`` of the repository.
A take is addressed by its relative path ``x.bvh`` in every folder: where
only the gzip-compressed ``x.bvh.gz`` exists (the embedded sample stores its
takes so; any user folder may), take_path finds that, and take_files lists a
folder's takes of either kind (one place for both, so callers never glob
``*.bvh`` themselves).
The repository root is the source checkout this file lives in (a dev build's
package links back into it), or, for an installed package, the checkout it
was built from when that still exists (recorded at build time in
``_source_root.txt``); an installed package without one knows only the
environment variable.
"""
from __future__ import annotations

import os
from pathlib import Path

#: Environment variable naming the full mocap folder.
MOCAP_ENV = "MOTIONPATCH_MOCAP"
#: The embedded sample, relative to the repository root.
SAMPLE_DIR = Path("data") / "sample"
_RECORDED_ROOT = Path(__file__).resolve().parent / "_source_root.txt"
#: A BVH file name ends so; COMPRESSED_SUFFIX is the same take gzip-compressed.
BVH_SUFFIX = ".bvh"
COMPRESSED_SUFFIX = BVH_SUFFIX + ".gz"


def is_compressed_name(name) -> bool:
    return os.fspath(name).lower().endswith(COMPRESSED_SUFFIX)


def is_bvh_name(name) -> bool:
    """A file name a BVH folder search picks up: `.bvh` or `.bvh.gz`."""
    return os.fspath(name).lower().endswith(BVH_SUFFIX) or is_compressed_name(name)


def take_path(folder, relative) -> Path:
    """folder / relative, a take addressed as `x.bvh`: that file when it
    exists, else `x.bvh.gz` when only the compressed take exists; the plain
    path when neither does (callers check, and say which file is missing)."""
    path = Path(folder) / relative
    if path.name.lower().endswith(BVH_SUFFIX) and not path.exists():
        packed = path.with_name(path.name + ".gz")
        if packed.is_file():
            return packed
    return path


def take_files(folder, pattern: str = "*.bvh") -> list[Path]:
    """The takes directly in `folder` whose name without a trailing `.gz`
    matches `pattern` (a glob ending in `.bvh`), plain or compressed, sorted
    by that name; a take held both ways is listed once, as the plain file."""
    if not pattern.lower().endswith(BVH_SUFFIX):
        raise ValueError(f"take pattern {pattern!r} must end in {BVH_SUFFIX}")
    folder = Path(folder)
    found = {}
    for path in sorted(folder.glob(pattern + ".gz")) + sorted(folder.glob(pattern)):
        if path.is_file():
            found[path.name[:-3] if is_compressed_name(path.name) else path.name] = path
    return [found[name] for name in sorted(found)]


def _is_repository(path: Path) -> bool:
    return (path / "pyproject.toml").is_file() and (path / "python" / "motionpatch").is_dir()


def repository_root() -> Path | None:
    """The source checkout of this package, or None (installed elsewhere)."""
    for parent in Path(__file__).resolve().parents:
        if _is_repository(parent):
            return parent
    try:
        recorded = Path(_RECORDED_ROOT.read_text(encoding="utf-8").strip())
    except OSError:
        return None
    return recorded if _is_repository(recorded) else None


def shared_mocap_dir(repo: Path | None = None) -> Path | None:
    """The full mocap folder as configured: $MOTIONPATCH_MOCAP, else
    ../shared/mocap beside the repository; None when neither can be named.
    The folder may not exist; callers check."""
    env = os.environ.get(MOCAP_ENV)
    if env:
        return Path(env).expanduser().resolve()
    repo = repo or repository_root()
    return None if repo is None else repo.parent / "shared" / "mocap"


def sample_mocap_dir(repo: Path | None = None) -> Path | None:
    """The embedded sample folder, or None when there is no repository."""
    repo = repo or repository_root()
    return None if repo is None else repo / SAMPLE_DIR


def choose_mocap(repo: Path | None = None) -> tuple[Path, str] | None:
    """(folder, "full" or "sample"): the full set when it exists, else the
    sample; None when neither exists (see missing_mocap_message)."""
    full = shared_mocap_dir(repo)
    if full is not None and full.is_dir():
        return full, "full"
    sample = sample_mocap_dir(repo)
    if sample is not None and sample.is_dir():
        return sample, "sample"
    return None


def missing_mocap_message(repo: Path | None = None) -> str:
    """What was looked for and what to do, for when choose_mocap finds nothing."""
    full = shared_mocap_dir(repo)
    sample = sample_mocap_dir(repo)
    looked = [f"  full set: {full if full else '(no repository found and $' + MOCAP_ENV + ' unset)'}"]
    looked.append(f"  embedded sample: {sample if sample else '(no repository found)'}")
    return ("no motion capture found; looked for\n" + "\n".join(looked) + "\n"
            f"Set {MOCAP_ENV} to a folder of the full set, or fetch it with scripts/get_mocap "
            f"(it downloads into ../shared/mocap beside the repository), or restore the "
            f"repository's {SAMPLE_DIR.as_posix()}/ (git checkout -- {SAMPLE_DIR.as_posix()}).")
