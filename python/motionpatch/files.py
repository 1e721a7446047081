"""Whole writes for every Python writer (docs/files.md).

The one atomic writer is native (common/file_io.h); this module only gives it
Python shapes:

    files.write_bytes(path, data)          # bytes as one unit
    files.write_text(path, text)           # UTF-8 text as one unit
    with files.temp_file(path, ".npz") as tmp:     # for writers that need a path
        np.savez(tmp, ...)                 # renamed over `path` on success
    with files.temp_folder(folder) as tmp: # multi-file outputs: one unit
        ...write files into tmp...         # swapped with `folder` on success

On any error (in the writer too) the temporary is removed, the target is
unchanged and a MotionPatchError names the target, not the temporary.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator, Union

from . import _core
from ._core import MotionPatchError

PathLike = Union[str, "os.PathLike[str]"]


def check_target(path: PathLike, folder: bool = False) -> None:
    """Fail now with the error the write would give later (missing folder, a
    folder where a file goes or the reverse), before a long job starts."""
    _core.check_write_target(os.fspath(path), folder)


def write_bytes(path: PathLike, data: bytes) -> None:
    _core.write_file_atomically(os.fspath(path), bytes(data))


def write_text(path: PathLike, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


@contextmanager
def _committed(temp: str, target: str, commit) -> Iterator[str]:
    try:
        yield temp
    except OSError as e:
        _core.discard_temp(temp)
        raise MotionPatchError(f"{target}: write failed: {e.strerror or e}") from None
    except BaseException:
        _core.discard_temp(temp)
        raise
    commit(temp, target)  # removes the temporary itself when it fails


@contextmanager
def temp_file(target: PathLike, suffix: str = "") -> Iterator[str]:
    """A temporary file path beside `target` (ending with `suffix`, so writers
    that pick the format from the extension keep it); renamed over `target`
    (fsynced, permissions kept, symlinks written through) when the block ends."""
    target = os.fspath(target)
    with _committed(_core.reserve_temp_file(target, suffix), target, _core.commit_temp_file) as temp:
        yield temp


@contextmanager
def temp_folder(target: PathLike) -> Iterator[str]:
    """An empty temporary folder beside `target`; when the block ends it
    replaces `target` in one rename (the old folder is removed afterwards)."""
    target = os.fspath(target)
    with _committed(_core.reserve_temp_folder(target), target, _core.commit_temp_folder) as temp:
        yield temp
