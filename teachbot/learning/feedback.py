"""Timely feedback during practice (§3.3.5, Fig 3-7): corrections in the tool frame.

A correction is a small rigid offset Δ in the robot's tool frame (brief, "Units":
X along the approach; move forward/backward ±X, left/right ±Y, up/down ±Z; roll
right/left ±rotation about X; turn or tilt down/up ±rotation about Y; turn left/right
±rotation about Z). It is applied to a pose by right-multiplication, X ← X·Δ, which
means the same in every frame: (F·X)·Δ = F·(X·Δ). So the refinement of the
executed task path, of Γ_W and of every object and object-oriented frame trajectory
is one and the same operation — that is how the refined trajectory is "generalized
into all frames" (§6.2.2.2) without a second learning pass.

Where it applies: from the sample the robot is at to the next engagement h_k (the
pose the hand acts at is what the teacher is adjusting), then fading out along the
departure with the departure weight λ2 (eq. 3-21), so the path stays continuous. In
the stored knowledge the offset also fades in over a short stretch before the
present sample, for the same reason.

Beyond the reference (§7.1.2.2: its steps were constant): repeating the same
correction within a few seconds grows its step; a correction against the present
motion is honoured like any other.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.generalization import blending_weights
from teachbot.learning.motion import cumulative_distance

#: tool-frame axis and sign of every feedback (brief, "Units"; reference Appendix A.1 §3.6)
_AXES = {
    ("move", "forward"): (0, +1), ("move", "backward"): (0, -1),
    ("move", "left"): (1, +1), ("move", "right"): (1, -1),
    ("move", "up"): (2, +1), ("move", "down"): (2, -1),
    ("roll", "right"): (0, +1), ("roll", "left"): (0, -1),
    ("turn", "down"): (1, +1), ("turn", "up"): (1, -1),
    ("turn", "left"): (2, +1), ("turn", "right"): (2, -1),
}


@dataclass(frozen=True)
class FeedbackSteps:
    translation_m: float = 0.005  # first step of a "move more …"
    rotation_rad: float = np.radians(2.0)  # first step of a "turn/roll more …"
    speed_factor: float = 1.25  # "move faster" multiplies the taught speeds by this, "slower" divides
    growth: float = 1.5  # the same correction again within ``repeat_window_s`` takes a bigger step
    repeat_window_s: float = 4.0
    max_translation_m: float = 0.03
    max_rotation_rad: float = np.radians(10.0)
    fade_in_s: float = 0.4  # stored knowledge: the offset fades in over this much taught time


@dataclass(frozen=True)
class Correction:
    """One tool-frame offset: ``translation`` (m) and ``rotation`` (rotation vector, rad)."""

    motion: str
    direction: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float]
    step: float  # the step taken (m or rad), for the acknowledgement
    repeat: int  # 1 for a first correction, 2 for the same one again, …


def tool_offset(motion: str, direction: str, step: float) -> tuple[np.ndarray, np.ndarray]:
    """(translation, rotation vector) in the tool frame for a feedback of ``step`` m or rad."""
    key = ("turn" if motion == "tilt" else motion, direction)
    if key not in _AXES:
        raise ValueError(f"'{motion} more {direction}' is not a correction the robot knows.")
    axis, sign = _AXES[key]
    vec = np.zeros(3)
    vec[axis] = sign * step
    return (vec, np.zeros(3)) if key[0] == "move" else (np.zeros(3), vec)


class FeedbackPolicy:
    """Turns a feedback utterance into a correction, growing the step when it is repeated."""

    def __init__(self, steps: FeedbackSteps | None = None) -> None:
        self.steps = steps or FeedbackSteps()
        self._last: tuple[str, str] | None = None
        self._last_t = -np.inf
        self._repeat = 0

    def correction(self, motion: str, direction: str, now: float) -> Correction:
        st = self.steps
        key = ("turn" if motion == "tilt" else motion, direction)
        if key == self._last and now - self._last_t <= st.repeat_window_s:
            self._repeat += 1
        else:
            self._repeat = 1
        self._last, self._last_t = key, now
        rotational = key[0] != "move"
        base, cap = (st.rotation_rad, st.max_rotation_rad) if rotational else (st.translation_m, st.max_translation_m)
        step = min(cap, base * st.growth ** (self._repeat - 1))
        dp, rv = tool_offset(*key, step)
        return Correction(key[0], direction, tuple(map(float, dp)), tuple(map(float, rv)), float(step), self._repeat)


# ---------------------------------------------------------------- where a correction applies

def path_weights(engagements: list[int], segment: np.ndarray, lambda2: np.ndarray, at: int) -> np.ndarray:
    """Weight of a correction given at path sample ``at``, per path sample.

    1 from ``at`` through the engagement h_k of the segment ``at`` belongs to; along the
    following departure λ2 (1 at h_k, falling to 0, eq. 3-21); 0 elsewhere. After the last
    engagement (the tail) the correction holds to the end.
    """
    n = len(segment)
    w = np.zeros(n)
    at = int(min(max(at, 0), n - 1))
    k = int(segment[at])
    if k >= len(engagements):
        w[at:] = 1.0
        return w
    h = int(engagements[k])
    w[at:h + 1] = 1.0
    if h + 1 < n:
        # up to (not including) the next engagement, whose λ2 = 1 belongs to its own departure
        end = int(engagements[k + 1]) if k + 1 < len(engagements) else n
        dep = np.arange(h + 1, end)
        w[dep] = np.clip(lambda2[dep], 0.0, 1.0)
    return w


def fade_in(weights: np.ndarray, t: np.ndarray, at: int, seconds: float) -> np.ndarray:
    """``weights`` with a quintic rise over ``seconds`` of taught time before sample ``at``."""
    out = np.asarray(weights, dtype=float).copy()
    t = np.asarray(t, dtype=float)
    before = np.arange(0, at)
    if seconds <= 0 or not len(before):
        return out
    f = np.clip(1.0 - (t[at] - t[before]) / seconds, 0.0, 1.0)
    rise = 6 * f ** 5 - 15 * f ** 4 + 10 * f ** 3
    out[before] = np.maximum(out[before], rise * out[at])
    return out


def offset_poses(positions: np.ndarray, quaternions: np.ndarray, weights: np.ndarray,
                 translation, rotation) -> None:
    """X_i ← X_i·Δ(w_i) in place: Δ(w) translates by w·translation and rotates by w·rotation (tool frame)."""
    idx = np.nonzero(np.asarray(weights) > 0)[0]
    if not len(idx):
        return
    w = np.asarray(weights, dtype=float)[idx]
    r = Rotation.from_quat(quaternions[idx])
    positions[idx] = positions[idx] + r.apply(w[:, None] * np.asarray(translation, dtype=float))
    quaternions[idx] = (r * Rotation.from_rotvec(w[:, None] * np.asarray(rotation, dtype=float))).as_quat()


def source_weights(path_w: np.ndarray, source: np.ndarray, n_source: int) -> np.ndarray:
    """Path-sample weights carried back to the Γ_W samples they came from."""
    out = np.zeros(n_source)
    np.maximum.at(out, np.asarray(source, dtype=int), np.asarray(path_w, dtype=float))
    return out


def refine_learned(task, weights: np.ndarray, correction: Correction | None = None,
                   speed_factor: float | None = None) -> None:
    """Refine a :class:`~teachbot.learning.storage.LearnedTask` in place (§3.3.5).

    A pose correction is applied to Γ_W and to every object and object-oriented frame
    trajectory (the same right-multiplication in each frame), and to the docking and
    engaged poses of the critical episodes it covers; the blending weights are
    recomputed from the refined Γ_W. A speed change multiplies the taught speeds by
    ``speed_factor ** w`` over the weighted samples.
    """
    g = task.generalization
    w = np.asarray(weights, dtype=float)
    if correction is not None:
        tr, rv = correction.translation, correction.rotation
        offset_poses(g.positions, g.quaternions, w, tr, rv)
        frames = []
        for f in (*g.object_frames, *g.oriented_frames):
            pos, quat = f.positions.copy(), f.quaternions.copy()
            offset_poses(pos, quat, w, tr, rv)
            frames.append(dataclasses.replace(f, positions=pos, quaternions=quat))
        k = len(g.object_frames)
        g.object_frames, g.oriented_frames = frames[:k], frames[k:]
        docking = []
        for d in g.docking:
            wd = float(w[min(d.end, len(w) - 1)])
            if wd > 0:
                poses = np.array([d.docking, d.engaged], dtype=float)
                offset_poses(poses[:, :3], poses[:, 3:], np.array([wd, wd]), tr, rv)
                d = dataclasses.replace(d, docking=tuple(map(float, poses[0])), engaged=tuple(map(float, poses[1])))
            docking.append(d)
        g.docking = docking
        if g.indices:
            g.blending = blending_weights(cumulative_distance(g.positions), g.indices)
    if speed_factor is not None:
        task.speed_factor = np.asarray(task.speed_factor, dtype=float) * np.power(float(speed_factor), w)
    task.refinements += 1
