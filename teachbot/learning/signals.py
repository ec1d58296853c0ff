"""Segmentation signals (§3.3.1.1): each turns a demonstration into candidate instants.

A signal is a small class with a ``kind``, its ``SignalParameters`` (weight w_k and
proximity spread of c_k) and ``candidates(context)``. Adding a signal (say a force
threshold) is one more class in the list handed to the segmenter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np
from scipy.signal import find_peaks

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.parameters import LearningParameters, SignalParameters


@dataclass(frozen=True)
class Candidate:
    """A candidate segmentation instant T_i^k (sample index) with its factor μ_i^k (eq. 3-3)."""

    index: int
    mu: float = 1.0


@dataclass
class SignalContext:
    """What the signals look at: the demonstration and its filtered motion."""

    demo: Demonstration
    positions: np.ndarray  # filtered (n, 3)
    quaternions: np.ndarray  # filtered (n, 4)
    msv: np.ndarray  # eq. 3-1, (n,)
    params: LearningParameters


class SegmentationSignal(Protocol):
    kind: str
    #: True when the signal's candidates are key events (kept through elimination)
    key_event: bool

    @property
    def parameters(self) -> SignalParameters: ...

    def candidates(self, context: SignalContext) -> list[Candidate]: ...


def local_minima(values: np.ndarray) -> np.ndarray:
    """Indices of local minima; a flat-bottomed minimum gives its middle sample."""
    v = np.asarray(values, dtype=float)
    if len(v) < 3:
        return np.zeros(0, dtype=int)
    # collapse runs of equal values, find minima of the run sequence, map back to run middles
    change = np.concatenate([[True], v[1:] != v[:-1]])
    starts = np.flatnonzero(change)
    ends = np.concatenate([starts[1:], [len(v)]]) - 1
    r = v[starts]
    inner = np.flatnonzero((r[1:-1] < r[:-2]) & (r[1:-1] < r[2:])) + 1
    return ((starts[inner] + ends[inner]) // 2).astype(int)


def local_maxima(values: np.ndarray) -> np.ndarray:
    return local_minima(-np.asarray(values, dtype=float))


def significant_minima(values: np.ndarray, depth_ratio: float) -> np.ndarray:
    """Local minima whose valley is at least ``depth_ratio`` deep on both sides.

    The depth is measured as a ratio (the lower of the two surrounding ridges over
    the minimum), so a hesitation of a slow fine adjustment counts as much as a stop
    between two fast movements, while ripples of the tracking noise do not.
    A ratio of 1 keeps every local minimum.
    """
    v = np.asarray(values, dtype=float)
    minima = local_minima(v)
    if depth_ratio <= 1.0 or len(minima) == 0:
        return minima
    floor = max(float(np.max(v)) * 1e-9, 1e-30)
    logv = -np.log(np.maximum(v, floor))
    peaks, props = find_peaks(logv, prominence=np.log(depth_ratio))
    return peaks.astype(int)


class MsvMinima:
    """Eq. 3-2: local MSV minima below δ_MSV = mean MSV, with μ from §5.2.3.

    μ = 1.0 for the candidate beside the MSV maxima, i.e. the deepest minimum of a
    valley of MSV below the mean that is bounded by supra-mean maxima on both
    sides; otherwise 0.7 / 0.3 / 0.1 by depth with σ̃ = min(0.8 μ_MSV, σ_MSV).
    """

    kind = "msv"
    key_event = False

    def __init__(self, params: LearningParameters | None = None) -> None:
        self._params = (params or LearningParameters()).msv

    @property
    def parameters(self) -> SignalParameters:
        return self._params

    def candidates(self, context: SignalContext) -> list[Candidate]:
        m = context.msv
        p = context.params
        mean = float(np.mean(m))
        threshold = p.msv_threshold_factor * mean
        sigma = min(0.8 * mean, float(np.std(m)))
        all_minima = significant_minima(m, p.msv_min_depth_ratio)
        minima = [int(i) for i in all_minima if m[i] < threshold]
        if p.msv_valley_ratio is not None:
            minima = sorted(set(minima) | set(self._valleys(m, all_minima, threshold, p.msv_valley_ratio)))
        below = m < threshold
        # label the valleys (maximal runs below the threshold)
        valley = np.cumsum(np.concatenate([[1], np.diff(below.astype(int)) != 0])) - 1
        n = len(m)
        first = {}
        last = {}
        for lab in np.unique(valley[below]) if np.any(below) else []:
            run = np.flatnonzero(valley == lab)
            first[int(lab)], last[int(lab)] = int(run[0]), int(run[-1])
        deepest: dict[int, int] = {}
        for i in minima:
            lab = int(valley[i])
            if lab not in deepest or m[i] < m[deepest[lab]]:
                deepest[lab] = i
        out = []
        for i in minima:
            lab = int(valley[i])
            # a clear valley above the threshold (``_valleys``) lies in no run below it
            bounded = lab in first and first[lab] > 0 and last[lab] < n - 1
            if bounded and deepest[lab] == i:
                mu = p.mu_beside_maximum
            elif m[i] <= mean - sigma / 2:
                mu = p.mu_deep
            elif m[i] <= mean - sigma / 4:
                mu = p.mu_medium
            else:
                mu = p.mu_shallow
            out.append(Candidate(int(i), mu))
        return out

    @staticmethod
    def _valleys(m: np.ndarray, minima: np.ndarray, threshold: float, ratio: float) -> list[int]:
        """Supra-threshold minima that are clear valleys between two supra-mean peaks."""
        peaks = local_maxima(m)
        peaks = peaks[m[peaks] > threshold]
        out = []
        for a, b in zip(peaks[:-1], peaks[1:]):
            inside = minima[(minima > a) & (minima < b)]
            if len(inside) == 0:
                continue
            k = int(inside[np.argmin(m[inside])])
            if threshold <= m[k] < ratio * min(m[a], m[b]):
                out.append(k)
        return out


class GripperChanges:
    """Instants the gripper status changed (close or open); μ = 1."""

    kind = "gripper"
    key_event = True

    def __init__(self, params: LearningParameters | None = None) -> None:
        self._params = (params or LearningParameters()).gripper

    @property
    def parameters(self) -> SignalParameters:
        return self._params

    def candidates(self, context: SignalContext) -> list[Candidate]:
        g = context.demo.gripper
        return [Candidate(int(i) + 1) for i in np.flatnonzero(np.diff(g) != 0)]


class VocalCues:
    """Instants the teacher gave a vocal segmentation cue ("next step"); μ = 1."""

    kind = "cue"
    key_event = False

    def __init__(self, params: LearningParameters | None = None) -> None:
        self._params = (params or LearningParameters()).cue

    @property
    def parameters(self) -> SignalParameters:
        return self._params

    def candidates(self, context: SignalContext) -> list[Candidate]:
        d = context.demo
        idx = sorted({d.index_at(e.t) for e in d.events_of("cue") if d.t[0] <= e.t <= d.t[-1]})
        return [Candidate(i) for i in idx]


class PourCommand:
    """Instants of the vocal command to pour ("start to pour to right"; not "stop pouring"); μ = 1."""

    kind = "pour"
    key_event = True

    def __init__(self, params: LearningParameters | None = None) -> None:
        self._params = (params or LearningParameters()).pour

    @property
    def parameters(self) -> SignalParameters:
        return self._params

    def candidates(self, context: SignalContext) -> list[Candidate]:
        d = context.demo
        starts = [e for e in d.events if e.pour_start]
        idx = sorted({d.index_at(e.t) for e in starts if d.t[0] <= e.t <= d.t[-1]})
        return [Candidate(i) for i in idx]


def default_signals(params: LearningParameters | None = None) -> list[SegmentationSignal]:
    """The four signals of §5.2.3 (the pour signal simply finds nothing in a pick-and-place)."""
    return [MsvMinima(params), GripperChanges(params), VocalCues(params), PourCommand(params)]


def signal_kinds(signals: Sequence[SegmentationSignal]) -> list[str]:
    return [s.kind for s in signals]
