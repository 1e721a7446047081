"""Option types of the `motionpatch` CLI: numbers checked (range, finite)
before anything reaches the native core, so a bad value is argparse's usage
error naming the option ("argument --characters: must be an integer in
[1, 100000], not '3000000000'"), never a pybind11 TypeError or a huge
allocation. Limits shared with the Python API live next to that API
(crowd.MAX_CHARACTERS, ...) and are imported here."""
from __future__ import annotations

import argparse
import math
from typing import Callable, Optional

SEED_MAX = (1 << 64) - 1  # seeds are unsigned 64-bit in the core
COUNT_MAX = (1 << 62)     # random-walk transitions are signed 64-bit in the core


def integer(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: a decimal integer in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {hi}], not {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {hi}], not {text!r}")
        return value
    parse.__name__ = "integer"
    return parse


def number(lo: Optional[float] = None, hi: Optional[float] = None, *, above: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number >= lo (> lo with above=True) and <= hi."""
    if lo is None and hi is None:
        want = "a finite number"
    elif hi is None:
        want = f"a finite number {'>' if above else '>='} {lo:g}"
    elif lo is None:
        want = f"a finite number <= {hi:g}"
    else:
        want = f"a number in {'(' if above else '['}{lo:g}, {hi:g}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {want}, not {text!r}") from None
        ok = math.isfinite(value) and (hi is None or value <= hi)
        if lo is not None:
            ok = ok and (value > lo if above else value >= lo)
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {want}, not {text!r}")
        return value
    parse.__name__ = "number"
    return parse


def seed() -> Callable[[str], int]:
    return integer(0, SEED_MAX)


def index_list(hi: int) -> Callable[[str], list]:
    """An argparse type: character indices in [0, hi] as "3,7,10-19" (a range
    includes both ends), in the order written; at most hi + 1 of them. A
    duplicate is left for the API to refuse (it names the position)."""
    want = f"indices in [0, {hi}] such as '0,5,10-19'"

    def parse(text: str) -> list:
        out: list = []
        for part in text.split(","):
            lo_text, dash, hi_text = part.strip().partition("-")
            try:
                lo = int(lo_text, 10)
                top = int(hi_text, 10) if dash else lo
            except ValueError:
                raise argparse.ArgumentTypeError(f"must be {want}, not {part.strip()!r}") from None
            if not 0 <= lo <= top <= hi:
                raise argparse.ArgumentTypeError(f"must be {want}, not {part.strip()!r}")
            if len(out) + (top - lo + 1) > hi + 1:  # bounded before the list grows
                raise argparse.ArgumentTypeError(f"lists more than {hi + 1} indices")
            out.extend(range(lo, top + 1))
        return out
    parse.__name__ = "index_list"
    return parse


def add_quiet(parser) -> None:
    """The --quiet option of the commands with a progress bar."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


class ProgressBar:
    """A progress callback drawing a bar on stderr (nothing when quiet or
    when stderr is not a terminal): `bar(fraction)`, or `bar.stage(name,
    fraction)` for work in named stages (the bar ends at stage "done")."""

    WIDTH = 30

    def __init__(self, label: str, quiet: bool, stream=None):
        import sys
        self.label, self.stream = label, sys.stderr if stream is None else stream
        self.quiet = quiet or not self.stream.isatty()

    def __call__(self, fraction: float):
        self._draw(self.label, fraction, fraction >= 1.0)
        return None

    def stage(self, name: str, fraction: float):
        self._draw(f"{name:<12}", fraction, name == "done")
        return None

    def _draw(self, label: str, fraction: float, last: bool) -> None:
        if self.quiet:
            return
        done = int(self.WIDTH * max(0.0, min(1.0, fraction)))
        self.stream.write(f"\r{label} [{'#' * done}{'.' * (self.WIDTH - done)}] {100 * fraction:5.1f}%")
        if last:
            self.stream.write("\n")
        self.stream.flush()
