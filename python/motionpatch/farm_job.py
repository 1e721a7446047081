"""Crowd shots as render-farm jobs: an Open Job Description template
(jobtemplate-2023-09, what AWS Deadline Cloud runs and `openjd run` runs
locally) whose one step renders frame chunks of a baked .blend headless.

    motionpatch farm-job SHOT.blend --frames 1-300 --chunk 25 --out job.yaml

Job parameters (overridable at submission): BlendFile, OutputDir (defaults
relative to the template's folder, as OpenJD requires; frames
written as OutputDir/frame_####.<ext>, the file format the .blend sets),
BlenderExecutable (default "blender"). Each task runs
    BLENDER --background --factory-startup BLEND --render-output OUT/frame_#### --render-frame A..B
--factory-startup: the baked .blend renders without the add-on or any user
preference, so every worker renders the same pixels. The template is checked
with openjd-model (motionpatch[farm]) before it is written.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
from pathlib import Path

from . import files
from ._core import MotionPatchError
from .extras import require

SPECIFICATION = "jobtemplate-2023-09"
#: OpenJD list ranges hold at most this many values (tasks per step).
MAX_CHUNKS = 1024
MAX_FRAME = 1_048_574  # Blender's MAXFRAME
_FRAMES = re.compile(r"^\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*)?$")


def parse_frames(text: str) -> tuple:
    """'1-300' or '42' -> (first, last), inclusive."""
    m = _FRAMES.match(str(text))
    if not m:
        raise MotionPatchError(f"--frames takes FIRST-LAST (e.g. 1-300) or one frame, not {text!r}")
    first = int(m.group(1))
    last = int(m.group(2)) if m.group(2) is not None else first
    if not (0 <= first <= last <= MAX_FRAME):
        raise MotionPatchError(f"--frames {text}: need 0 <= first <= last <= {MAX_FRAME}")
    return first, last


def chunks(first: int, last: int, chunk: int) -> list:
    """Blender frame ranges 'A..B' of at most `chunk` frames covering first..last."""
    if chunk < 1:
        raise MotionPatchError(f"--chunk must be at least 1 frame, not {chunk}")
    count = (last - first) // chunk + 1
    if count > MAX_CHUNKS:
        raise MotionPatchError(f"{last - first + 1} frames in chunks of {chunk} make {count} tasks; an OpenJD step "
                               f"holds at most {MAX_CHUNKS}: use --chunk {-(-(last - first + 1) // MAX_CHUNKS)} or more")
    return [f"{a}..{min(a + chunk - 1, last)}" for a in range(first, last + 1, chunk)]


def job_template(blend, first: int, last: int, chunk: int, *, output=None, blender: str = "blender",
                 job_dir=".") -> dict:
    """The OpenJD job template (a dict) rendering frames first..last of `blend` in chunks.
    Default paths are relative to `job_dir`, the template's folder (OpenJD joins them to it)."""
    blend = Path(blend).resolve()
    output = Path(output).resolve() if output else blend.parent / "render"
    job_dir = Path(job_dir).resolve()
    return {
        "specificationVersion": SPECIFICATION,
        "name": f"MotionPatch render {blend.stem} {first}-{last}",
        "parameterDefinitions": [
            {"name": "BlendFile", "type": "PATH", "objectType": "FILE", "dataFlow": "IN", "default": os.path.relpath(blend, job_dir),
             "description": "The baked crowd shot (.blend); renders without the add-on"},
            {"name": "OutputDir", "type": "PATH", "objectType": "DIRECTORY", "dataFlow": "OUT",
             "default": os.path.relpath(output, job_dir), "description": "Frames are written as OutputDir/frame_####"},
            {"name": "BlenderExecutable", "type": "STRING", "minLength": 1, "default": blender,
             "description": "Blender to render with (a path or a command on the worker's PATH)"},
        ],
        "steps": [{
            "name": "Render",
            "parameterSpace": {"taskParameterDefinitions": [
                {"name": "Frames", "type": "STRING", "range": chunks(first, last, chunk)}]},
            "script": {"actions": {"onRun": {
                "command": "{{Param.BlenderExecutable}}",
                "args": ["--background", "--factory-startup", "{{Param.BlendFile}}",
                         "--render-output", "{{Param.OutputDir}}/frame_####", "--render-frame", "{{Task.Param.Frames}}"],
            }}},
        }],
    }


def check_template(template: dict) -> None:
    """openjd-model's validation; MotionPatchError with its message."""
    require("openjd.model", "farm-job")
    from openjd.model import DecodeValidationError, decode_job_template
    try:
        decode_job_template(template=template)
    except DecodeValidationError as e:
        raise MotionPatchError(f"the job template is not valid Open Job Description: {e}") from None


def _yaml_text(template: dict) -> str:
    """YAML through PyYAML when present, else JSON (which is YAML too: Blender's Python has no PyYAML)."""
    try:
        import yaml
    except ImportError:
        return json.dumps(template, indent=2) + "\n"
    return yaml.safe_dump(template, sort_keys=False)


def can_validate() -> bool:
    try:
        return importlib.util.find_spec("openjd.model") is not None
    except (ImportError, ValueError):
        return False


def write_job(path, blend, frames: str, chunk: int, *, output=None, blender: str = "blender",
              validate: bool = True) -> dict:
    """Validate (openjd-model; validate=False skips it where it is not installed, as in
    Blender) and write the template to `path` (YAML, written whole). Returns the template."""
    if validate:
        require("openjd.model", "farm-job")
    if not Path(blend).is_file():
        raise MotionPatchError(f"{blend}: no such .blend file (save the baked shot first)")
    first, last = parse_frames(frames)
    template = job_template(blend, first, last, int(chunk), output=output, blender=blender,
                            job_dir=Path(os.path.abspath(path)).parent)
    if validate:
        check_template(template)
    files.write_text(os.fspath(path), _yaml_text(template))
    return template
