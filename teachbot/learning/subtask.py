"""One learned subtask on its own: the part of a learned task that its primitive subtasks cover.

The reference's coarse partition (Table 3-1) names the key events of previously learned
subtasks as a source for a new task; to perform such a subtask by itself, or to copy it into
another task, the robot needs the part of Γ_W (eq. 3-13) that belongs to it, with the frames,
blending, skills and speed factors of those samples only.

* :func:`subtask_span` — the samples of Γ_W a subtask covers (from its primitives' stretches);
* :func:`learned_part` — a :class:`LearnedTask` of those samples alone, ready for planning
  (its first engagement merges from wherever the robot is, as ``slice_generalized`` prepares);
* :func:`holding_at` — the primitive that left the hand closed at a sample (a subtask starting
  there needs that one first).

Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from teachbot.learning.ordering import slice_generalized
from teachbot.learning.storage import LearnedTask, PrimitiveStretch, SkillStep


@dataclass(frozen=True)
class SubtaskSpan:
    """The samples [start, end) of Γ_W that a subtask's primitives ``primitives`` cover."""

    start: int
    end: int
    primitives: tuple[str, ...]

    @property
    def samples(self) -> int:
        return self.end - self.start


def subtask_span(task: LearnedTask, primitives: Sequence[str]) -> SubtaskSpan | None:
    """The span of the learned stretches of ``primitives`` (a subtask's primitive descendants, in
    order); None when one of them has no stretch in ``task`` or they are not one run of stretches."""
    wanted = list(primitives)
    names = [p.name for p in task.primitives]
    if not wanted:
        return None
    for k in range(len(names) - len(wanted) + 1):
        if names[k:k + len(wanted)] == wanted:
            stretches = task.primitives[k:k + len(wanted)]
            start, last = stretches[0].start, stretches[-1].end
            return SubtaskSpan(int(start), int(min(task.n, last + 1)), tuple(wanted))
    return None


def _own(task: LearnedTask, span: SubtaskSpan, sample: int) -> bool:
    """Whether ``sample`` belongs to one of the span's primitives (a sample two stretches share, the
    end of one and the start of the next, is the earlier one's, as in ``primitives_on``)."""
    return span.start <= sample < span.end and task.primitive_at(sample) in span.primitives


def holding_at(task: LearnedTask, span: SubtaskSpan) -> str | None:
    """The primitive before ``span`` whose "close" left the hand holding something where the span
    starts (None: the hand is open there, or was never closed before it)."""
    last: SkillStep | None = None
    for skill in sorted(task.skills, key=lambda s: s.index):
        if skill.index > span.start or _own(task, span, skill.index):
            break
        if skill.kind in ("close", "open"):
            last = skill
    if last is None or last.kind != "close":
        return None
    return task.primitive_at(last.index) or "the step before it"


def learned_part(task: LearnedTask, span: SubtaskSpan, name: str | None = None) -> LearnedTask:
    """The learned task restricted to ``span``: Γ_W, frames and blending sliced (``slice_generalized``,
    so the first engagement inside merges from the pose the robot is in), skills and primitive
    stretches that lie inside it re-indexed from its start, its speed factors. Shapes: every
    per-sample array is (span.samples, …)."""
    start, end = span.start, span.end
    gen = slice_generalized(task.generalization, start, end, engagement_samples=task.engagement_samples)
    skills = []
    for s in task.skills:
        if _own(task, span, s.index):
            resume = None if s.resume_index is None else min(max(s.resume_index - start, 0), end - start - 1)
            skills.append(replace(s, index=s.index - start, resume_index=resume))
    stretches = [PrimitiveStretch(p.name, max(p.start, start) - start, min(p.end, end - 1) - start)
                 for p in task.primitives if p.end >= start and p.start < end and p.name in span.primitives]
    return LearnedTask(task_name=name or task.task_name, generalization=gen, object_names=list(task.object_names),
                       engagement_samples=[int(ix.h) for ix in gen.indices], skills=skills, primitives=stretches,
                       speed_factor=np.asarray(task.speed_factor, dtype=float)[start:end].copy(),
                       refinements=task.refinements, relationships=dict(task.relationships))


def whole_weights(part_weights: np.ndarray, span: SubtaskSpan, n: int) -> np.ndarray:
    """Weights over a part's samples (span.samples,) placed on the whole task's Γ_W (n,)."""
    out = np.zeros(int(n))
    w = np.asarray(part_weights, dtype=float)[: span.samples]
    out[span.start:span.start + len(w)] = w
    return out
