"""motionpatch farm-job SHOT.blend --frames 1-300 --chunk 25 --out job.yaml [--output DIR] [--blender EXE]"""
from __future__ import annotations

from ..cli_options import integer


def register(sub) -> None:
    p = sub.add_parser("farm-job", help="an Open Job Description template rendering a baked shot in frame chunks "
                                        "(needs motionpatch[farm])")
    p.add_argument("blend", help="the baked shot (.blend)")
    p.add_argument("--frames", required=True, help="FIRST-LAST, inclusive (e.g. 1-300)")
    p.add_argument("--chunk", type=integer(1, 1 << 20), default=25, help="frames per task (default 25)")
    p.add_argument("--out", required=True, help="job template to write (.yaml)")
    p.add_argument("--output", metavar="DIR", help="default OutputDir parameter (default: render/ beside the .blend)")
    p.add_argument("--blender", default="blender", help="default BlenderExecutable parameter (default: blender)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..extras import require
    require("openjd.model", "farm-job")  # said before any work
    from ..farm_job import write_job
    t = write_job(args.out, args.blend, args.frames, args.chunk, output=args.output, blender=args.blender)
    tasks = t["steps"][0]["parameterSpace"]["taskParameterDefinitions"][0]["range"]
    print(f"wrote {args.out}: {len(tasks)} tasks ({tasks[0]} .. {tasks[-1]}); check with  openjd check {args.out}")
    return 0
