"""The CLI's progress bar (cli_options.ProgressBar, shared by build-tile and
export-usd): drawn only on a terminal, clamped, ended by a newline."""
from __future__ import annotations

import io

from motionpatch.cli_options import ProgressBar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_bar_draws_on_a_terminal_only_and_ends_its_line():
    out = _Terminal()
    bar = ProgressBar("export-usd", quiet=False, stream=out)
    bar(0.5)
    bar(1.5)  # clamped
    assert out.getvalue() == ("\rexport-usd [" + "#" * 15 + "." * 15 + "]  50.0%"
                              "\rexport-usd [" + "#" * 30 + "] 150.0%\n")
    staged = _Terminal()
    bar = ProgressBar("build-tile", quiet=False, stream=staged)
    bar.stage("similarity", 0.1)
    bar.stage("done", 1.0)
    assert staged.getvalue() == ("\rsimilarity   [###" + "." * 27 + "]  10.0%"
                                 "\rdone         [" + "#" * 30 + "] 100.0%\n")
    for quiet, stream in ((True, _Terminal()), (False, io.StringIO())):  # asked quiet, or not a terminal
        ProgressBar("x", quiet, stream)(0.5)
        assert stream.getvalue() == ""
