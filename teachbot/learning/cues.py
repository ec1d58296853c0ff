"""Vocal segmentation cues as evidence with a timing model (the brief's contract; eq. 3-11).

A teacher says a cue ("first step", "next step", "next subtask", "then", "now", "okay
next" …) from about ``lead_s`` = 0.5 s before to ``lag_s`` = 1.5 s after the motion of
the new primitive begins; some boundaries get no cue, some cues are spurious or
repeated. A cue is therefore not a boundary of its own: it supports (Φ of eq. 3-11) the
candidate boundary whose transition zone it fits — the zone's motion onset lies in
[c − lag, c + lead], or the cue is said inside the zone — and, of those, the change
nearest before the cue. A cue that fits no candidate is spurious and supports nothing;
repeated cues support their boundary once. A cue announcing the first step, or said
before the first movement, marks the start of the demonstration, not a transition.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from teachbot.learning.parameters import CueTiming


def starts_demonstration(text: str) -> bool:
    """A cue that announces the first step."""
    return "first" in text.lower()


def fits(cue_t: float, zone_start: float, onset: float, timing: CueTiming) -> bool:
    """Whether a cue at ``cue_t`` can announce the motion that begins at ``onset`` after a
    transition zone starting at ``zone_start``."""
    return zone_start - timing.lead_s - timing.slack_s <= cue_t <= onset + timing.lag_s + timing.slack_s


def cue_support(cues: Sequence[float], zones: Sequence[tuple[float, float]], timing: CueTiming,
                first_onset: float | None = None, secondary: Sequence[bool] | None = None) -> np.ndarray:
    """Φ weight per candidate boundary, shape (len(zones),).

    ``zones[k]`` = (zone start, motion onset) of candidate boundary k, in seconds (equal
    for an instant). Each cue supports the fitting candidate nearest before it: the one
    with the latest zone start not after the cue, else (a cue said just before the motion
    begins) the earliest fitting one. ``secondary[k]`` marks a candidate that is only another
    reading of a change (``phases.PhaseChange.options``). Candidates the cue fits within the
    timing model itself (said in the pause, or from ``lead_s`` before to ``lag_s`` after the
    motion begins, without ``slack_s``) come first, a primary change before an option;
    an option is supported only when the cue fits no primary change as well, and never by a cue
    said before the hand stopped for it (more than ``lead_s`` before its motion). Cues before
    ``first_onset`` (the first movement) support nothing.
    """
    out = np.zeros(len(zones))
    if not len(zones):
        return out
    starts = np.array([z[0] for z in zones])
    second = np.zeros(len(zones), dtype=bool) if secondary is None else np.asarray(secondary, dtype=bool)
    for c in cues:
        if first_onset is not None and c < first_onset - timing.lead_s:
            continue
        ok = [k for k, (z0, on) in enumerate(zones) if fits(c, z0, on, timing)]
        if not ok:
            continue
        # a change the cue fits without the slack first, then a reading (option) it fits so, then
        # the rest: a primary change, then an option
        strict = [k for k in ok if min(zones[k][0], zones[k][1] - timing.lead_s) <= c <= zones[k][1] + timing.lag_s]
        # another reading of a change is not announced by a cue said before the hand has stopped
        # for it (earlier than ``lead_s`` before its motion begins): the slack is for a late onset
        ok = [k for k in ok if not second[k] or c >= min(zones[k][0], zones[k][1] - timing.lead_s)]
        if not ok:
            continue
        ok = ([k for k in strict if not second[k]] or [k for k in strict if second[k]]
              or [k for k in ok if not second[k]] or ok)
        before = [k for k in ok if starts[k] <= c]
        k = max(before, key=lambda i: starts[i]) if before else min(ok, key=lambda i: starts[i])
        out[k] = max(out[k], timing.weight)
    return out
