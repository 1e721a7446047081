"""Which library frame every character plays: the crowd's output as frames of
one library, for bakes that store the library's motion once (the Blender
add-on's shared bake, docs/addon.md).

    result, played = simulate_played(crowd, seconds)
    played[c, t]   # library motion frame character c played at output frame t

`result` is exactly what `crowd.simulate(seconds)` returns (same poses,
same statistics: stepping frame by frame is the same simulation).
"""
from __future__ import annotations

import numpy as np

from ._core import MotionPatchError
from .crowd import Crowd, CrowdResult, MAX_SECONDS, check_pose_memory, finite_number


def played_frames(crowd: Crowd) -> np.ndarray:
    """(characters,) int32: library frame each character played at the last
    output frame (-2 before the first step)."""
    return np.asarray(crowd._core.played_frames(), dtype=np.int32)


class PlayedRun:
    """A simulation recorded with its played frames, advanced in pieces (so a
    caller can show progress and stop between them):

        run = PlayedRun(crowd, seconds)
        while not run.done:
            run.advance(30)
        run.result, run.played
    """

    def __init__(self, crowd: Crowd, seconds: float):
        seconds = finite_number(seconds, "seconds")
        if seconds > MAX_SECONDS:
            raise MotionPatchError(f"seconds must be at most {MAX_SECONDS:g} per simulate() call, not {seconds:g}")
        self.crowd = crowd
        self.frames = int(round(seconds * crowd.fps))
        n, J = crowd.characters, crowd.joints
        check_pose_memory(n, self.frames, J)
        self.rotations = np.empty((n, self.frames, J, 4), np.float32)
        self.roots = np.empty((n, self.frames, 3), np.float32)
        self.played = np.empty((n, self.frames), np.int32)
        self._rot1 = np.empty((n, 1, J, 4), np.float32)
        self._root1 = np.empty((n, 1, 3), np.float32)
        self.start = crowd.frame
        self.t = 0

    @property
    def done(self) -> bool:
        return self.t >= self.frames

    def advance(self, frames: int) -> None:
        """Step up to `frames` more output frames (one at a time: the played
        frame is read after each)."""
        core = self.crowd._core
        for _ in range(min(int(frames), self.frames - self.t)):
            core.step(1, self._rot1, self._root1)
            self.rotations[:, self.t] = self._rot1[:, 0]
            self.roots[:, self.t] = self._root1[:, 0]
            self.played[:, self.t] = played_frames(self.crowd)
            self.t += 1

    @property
    def result(self) -> CrowdResult:
        c = self.crowd
        return CrowdResult(self.rotations[:, :self.t], self.roots[:, :self.t], c.fps, c.joint_names, c.parents,
                           c.offsets, c.stats, start_frame=self.start, frames=self.t, styles=c.row_styles(),
                           style_names=list(c.style_names))


def simulate_played(crowd: Crowd, seconds: float) -> tuple[CrowdResult, np.ndarray]:
    """crowd.simulate(seconds) plus (characters, frames) int32 played frames."""
    run = PlayedRun(crowd, seconds)
    run.advance(run.frames)
    return run.result, run.played
