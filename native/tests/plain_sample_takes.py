"""Plain copies of the embedded sample's first normal walk takes, for the C++
tests: the sample stores every take gzip-compressed and the core reads BVH
text only (the Python package reads .bvh.gz). Run by CMake at configure time:

    python3 plain_sample_takes.py SAMPLE_DIR OUT_DIR COUNT

writes the first COUNT `*_normal_*` takes of the Bandai walk, walk-turn-left
and walk-turn-right folders (sorted by path) into OUT_DIR as NAME.bvh,
replacing what OUT_DIR held. Standard library only."""
import gzip
import shutil
import sys
from pathlib import Path


def main() -> int:
    sample, out, count = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    root = sample / "bandai_namco" / "dataset-2"
    takes = sorted(str(p) for sub in ("walk", "walk-turn-left", "walk-turn-right")
                   for p in (root / sub).glob("*_normal_*.bvh*"))
    if len(takes) < count:
        print(f"{root}: {len(takes)} normal walk takes, the C++ tests need {count}", file=sys.stderr)
        return 1
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    for take in takes[:count]:
        name = Path(take).name.removesuffix(".gz")
        opener = gzip.open if take.endswith(".gz") else open
        with opener(take, "rb") as src, open(out / name, "wb") as dst:
            shutil.copyfileobj(src, dst)
    return 0


if __name__ == "__main__":
    sys.exit(main())
