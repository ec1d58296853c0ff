"""The operator's hand: lognormal submovements, tremor, and the tracker that streams it.

Human aimed movements are a primary submovement followed by corrective ones, each
started after the eye has seen where the last one went (Woodworth 1899; Meyer et al.
1988's stochastic optimized-submovement model). Each submovement's speed follows a
lognormal curve in time (Plamondon's kinematic theory of rapid movements, 1995: a
fast rise and a long tail), and overlapping submovements add up, so a correction that
starts before the primary has ended gives one continuous but uneven speed profile.
The hand pose is

    p(t) = p_base + Σ_j D_j · Λ(t − t0_j; μ_j, σ_j)
    R(t) = exp([Σ_j r_j · Λ(t − t0_j; μ_j, σ_j)]×) · R_base

with Λ the lognormal cumulative distribution, D_j (m, world frame) and r_j (rotation
vector, rad, world frame) each submovement's displacement. The base is folded forward
whenever no submovement is active, so the sum of rotation vectors never grows large.

The tracker (:class:`TrackedHand`) is the hand-pose source the Teleoperation Agent
follows: it samples the hand at the tracker's rate (30–60 Hz, the brief), adds its
measurement noise and delivers each sample ``latency`` seconds late, as a camera-based
hand tracker does (§4.2.2: stereo cameras track markers on a glove).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import erf

from teachbot.hardware.interfaces import HandSample

_SQRT2 = math.sqrt(2.0)
#: A stroke is taken to begin where Λ = 0.1 % (z = −3.09) and to end where Λ = 99 % (z = 2.33);
#: the last per cent is folded into the end (the speed there is ~5 % of the peak), so a
#: slow movement does not creep on for seconds.
_START_Z = -3.09
_END_Z = 2.33
_END_F = 0.5 * (1.0 + math.erf(_END_Z / _SQRT2))


@dataclass(frozen=True)
class Submovement:
    """One lognormal stroke of the hand; it starts moving at ``onset`` (s)."""

    t0: float
    d_pos: np.ndarray  # (3,) m, world frame
    d_rot: np.ndarray  # (3,) rotation vector, rad, world frame
    mu: float
    sigma: float

    def fraction(self, t: float) -> float:
        """Λ(t − t0; μ, σ), scaled to reach 1 at :attr:`end`: how much of the stroke is done."""
        if t >= self.end:
            return 1.0
        dt = t - self.t0
        if dt <= 0.0:
            return 0.0
        return min(1.0, 0.5 * (1.0 + float(erf((math.log(dt) - self.mu) / (self.sigma * _SQRT2)))) / _END_F)

    @property
    def onset(self) -> float:
        return self.t0 + math.exp(self.mu + _START_Z * self.sigma)

    @property
    def end(self) -> float:
        return self.t0 + math.exp(self.mu + _END_Z * self.sigma)


def _spread(sigma: float) -> float:
    """(end − onset) / exp(μ) of a stroke of shape σ."""
    return math.exp(_END_Z * sigma) - math.exp(_START_Z * sigma)


def stroke(start: float, d_pos, d_rot, duration: float, sigma: float) -> Submovement:
    """A submovement that starts moving at ``start`` and ends ``duration`` s later."""
    duration = max(duration, 0.08)
    mu = math.log(duration / _spread(sigma))
    t0 = start - math.exp(mu + _START_Z * sigma)
    return Submovement(t0, np.asarray(d_pos, float), np.asarray(d_rot, float), mu, sigma)


def peak_factor(sigma: float) -> float:
    """Peak speed × duration / distance of a stroke of shape σ (2.2 at σ = 0.27; a minimum-jerk
    stroke's is 1.875)."""
    return math.exp(sigma**2 / 2) * _spread(sigma) / (sigma * math.sqrt(2 * math.pi)) / _END_F


def stroke_duration(distance: float, angle: float, peak_speed: float, peak_rate: float, sigma: float,
                    fitts_a: float, fitts_b: float, width: float) -> float:
    """The stroke's duration: Fitts' law T = a + b·log2(1 + D/W) (Fitts 1954; MacKenzie 1992's
    form), lengthened until the lognormal's peak speed stays under ``peak_speed`` (m/s) and
    ``peak_rate`` (rad/s)."""
    t_fitts = fitts_a + fitts_b * math.log2(1.0 + max(distance, angle * 0.07) / max(width, 1e-4))
    k = peak_factor(sigma)
    t_speed = max(distance * k / max(peak_speed, 1e-6), angle * k / max(peak_rate, 1e-6))
    return max(t_fitts, t_speed)


class Hand:
    """The operator's planned hand pose: a base pose plus the active submovements."""

    def __init__(self, pose) -> None:
        pose = np.asarray(pose, float)
        self.base_pos = pose[:3].copy()
        self.base_rot = Rotation.from_quat(pose[3:])
        self.strokes: list[Submovement] = []
        self.grip = 0

    def add(self, s: Submovement) -> None:
        self.strokes.append(s)

    def busy(self, t: float) -> bool:
        return any(s.end > t for s in self.strokes)

    def _fold(self, t: float) -> None:
        if self.strokes and not self.busy(t):
            pos, rot = self.final_pose()
            self.base_pos, self.base_rot = pos, rot
            self.strokes = []

    def pose_at(self, t: float) -> tuple[np.ndarray, Rotation]:
        self._fold(t)
        pos = self.base_pos.copy()
        rotvec = np.zeros(3)
        for s in self.strokes:
            f = s.fraction(t)
            pos += s.d_pos * f
            rotvec += s.d_rot * f
        return pos, Rotation.from_rotvec(rotvec) * self.base_rot

    def final_pose(self) -> tuple[np.ndarray, Rotation]:
        """Where the hand ends once every active stroke is done (the operator's intended pose)."""
        pos = self.base_pos + sum((s.d_pos for s in self.strokes), np.zeros(3))
        rotvec = sum((s.d_rot for s in self.strokes), np.zeros(3))
        return pos, Rotation.from_rotvec(rotvec) * self.base_rot

    def remaining(self, t: float) -> float:
        """Seconds until the last active stroke ends."""
        return max([s.end - t for s in self.strokes] + [0.0])


class Tremor:
    """Band-limited noise: physiological tremor (8–12 Hz) and slow postural drift (< 1 Hz).

    Each is a sum of a few sinusoids with random phases and frequencies, so it is smooth
    and deterministic for a seed. Amplitudes in metres (and radians for ``angular``)."""

    def __init__(self, rng: np.random.Generator, tremor_m: float, drift_m: float, angular: float) -> None:
        def bank(n, lo, hi):
            return rng.uniform(lo, hi, (n, 3)), rng.uniform(0, 2 * math.pi, (n, 3))

        self.fast = bank(3, 8.0, 12.0)
        self.slow = bank(3, 0.15, 0.8)
        self.rot = bank(3, 0.2, 1.5)
        self.tremor_m, self.drift_m, self.angular = tremor_m, drift_m, angular

    @staticmethod
    def _eval(bank, t: float) -> np.ndarray:
        freq, phase = bank
        return np.sin(2 * math.pi * freq * t + phase).sum(axis=0) / math.sqrt(len(freq))

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        pos = self.tremor_m * self._eval(self.fast, t) + self.drift_m * self._eval(self.slow, t)
        return pos, self.angular * self._eval(self.rot, t)


class TrackedHand:
    """A :class:`~teachbot.hardware.interfaces.HandPoseSource`: the hand as the tracker sees it.

    :meth:`update` is called once per control period with the present time; it samples the
    hand at the tracker's ticks up to then. :meth:`sample_at` (called by the Teleoperation
    Agent) returns the newest sample the tracker has delivered, i.e. taken at least
    ``latency`` s earlier. The stream never ends on its own (``duration() is None``): the
    operator says "stop following me"."""

    def __init__(self, hand: Hand, tremor: Tremor, rate_hz: float, latency: float,
                 noise_m: float, rng: np.random.Generator) -> None:
        self.hand = hand
        self.tremor = tremor
        self.period = 1.0 / rate_hz
        self.latency = latency
        self.noise_m = noise_m
        self.rng = rng
        self.t0: float | None = None  # the stream clock's origin (simulated time at attach)
        self._next_tick = 0.0
        self._samples: deque[HandSample] = deque(maxlen=64)
        self.still = False  # the hand rests on something: no tremor (before the demonstration)

    def _measure(self, t: float) -> HandSample:
        pos, rot = self.hand.pose_at(t)
        if not self.still:
            d_pos, d_rot = self.tremor.at(t)
            pos = pos + d_pos + self.rng.normal(0.0, self.noise_m, 3)
            rot = Rotation.from_rotvec(d_rot) * rot
        return HandSample(t, (*map(float, pos), *map(float, rot.as_quat())), int(self.hand.grip))

    def update(self, t: float) -> None:
        """Take the tracker's samples up to stream time ``t``."""
        while self._next_tick <= t + 1e-9:
            self._samples.append(self._measure(self._next_tick))
            self._next_tick += self.period

    def sample_at(self, t: float) -> HandSample | None:
        self.update(t)
        ready = [s for s in self._samples if s.t <= t - self.latency + 1e-9]
        chosen = ready[-1] if ready else self._samples[0]
        return HandSample(float(t), chosen.pose, chosen.grip)

    def duration(self) -> None:
        return None


__all__ = ["Hand", "Submovement", "TrackedHand", "Tremor", "peak_factor", "stroke", "stroke_duration"]
