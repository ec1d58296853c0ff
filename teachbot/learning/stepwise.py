"""Step-by-step teaching results (stage 3) as extra demonstrations of their subtasks (§3.2, §3.3).

A step recording is a `teachbot-demonstration/1` record of one subtask taught on its
own ("the next subtask is grasp knife", then teleoperation), with the subtask's name.
The subtask may be primitive or not; it stands for the consecutive primitives under it.

Each recording is learned on its own (segmentation, assignment to its primitives) and
serves twice in learning the whole demonstration:

* extra data: the motion each primitive showed becomes part of its expectation
  (§3.3.2 says the word/motion relations are computed from the robot's experience):
  the direction it mostly moved when its words name none, and whether it was a fine
  adjustment or a gross movement when its words do not say;
* a coarse hypothesis (Table 3-1, line 1, way 3): the recording's inner boundaries,
  placed at the same fractions of path length inside the whole demonstration's span
  of the subtask, anchor the coarse-to-fine search.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.matching import MotionExpectation
from teachbot.learning.task import TaskNode, TaskStructure, task_from_tree


@dataclass(frozen=True)
class StepRecording:
    """One subtask demonstrated on its own in stage 3."""

    subtask: str  # the subtask's name, as in the task structure
    demo: Demonstration


@dataclass(frozen=True)
class PrimitiveMotion:
    """What one primitive did in a step recording."""

    primitive: int  # index in the whole task
    displacement: np.ndarray  # world, m
    path_length: float  # m
    duration: float  # s
    peak_speed_ratio: float  # peak √MSV over the recording's mean speed V̄
    path_fraction: float  # share of the recording's path (up to its last hand action) this primitive covers


@dataclass
class StepResult:
    """A step recording learned on its own: ``result`` is its LearningResult."""

    recording: StepRecording
    first: int  # index of its first primitive in the whole task
    last: int
    result: object
    motions: list[PrimitiveMotion]

    @property
    def success(self) -> bool:
        return bool(self.result.success)


def _find(node: TaskNode, name: str) -> TaskNode | None:
    if " ".join(node.name.lower().split()) == name:
        return node
    for c in node.children:
        hit = _find(c, name)
        if hit is not None:
            return hit
    return None


def subtask_range(task: TaskStructure, name: str) -> tuple[int, int]:
    """The first and last primitive index under the subtask called ``name``."""
    key = " ".join(name.lower().split())
    node = _find(task.root, key)
    if node is None:
        raise ValueError(f"the task '{task.name}' has no subtask called '{name}'")
    leaves = task_from_tree(node).primitives
    names = [p.name for p in task.primitives]
    first = names.index(leaves[0].name)
    return first, first + len(leaves) - 1


def sub_task(task: TaskStructure, first: int, last: int, name: str) -> TaskStructure:
    """A task made of the primitives first..last (their slots and hand actions kept)."""
    prims = task.primitives[first:last + 1]
    root = TaskNode(name, children=[TaskNode(p.name, hand_actions=p.hand_actions, primitive=True, slots=p.slots)
                                    for p in prims])
    return task_from_tree(root)


def motions_of(result, first: int) -> list[PrimitiveMotion]:
    """Per-primitive motion of a learned step recording (filtered trajectory)."""
    demo = result.demo
    pos = result.votes.context.positions
    d = result.votes.cumulative_distance
    speed = result.votes.speed
    vbar = result.votes.mean_speed
    key = [e.index for e in result.engagements if e.kind in ("close", "open")]
    tail = max(key) if key else demo.n - 1
    total = max(float(d[tail]), 1e-9)
    out = []
    for j, span in enumerate(result.spans):
        a = demo.index_at(span.start)
        b = min(demo.index_at(span.end), tail) if j == len(result.spans) - 1 else demo.index_at(span.end)
        b = max(b, a)
        out.append(PrimitiveMotion(first + j, pos[b] - pos[a], float(d[b] - d[a]), float(demo.t[b] - demo.t[a]),
                                   float(np.max(speed[a:b + 1]) / vbar) if speed is not None else 0.0,
                                   float(d[b] - d[a]) / total))
    return out


def learn_steps(learner, task: TaskStructure, steps: Sequence[StepRecording]) -> list[StepResult]:
    """Learn every step recording on its own subtask (no generalization, no steps of its own)."""
    out = []
    for rec in steps:
        first, last = subtask_range(task, rec.subtask)
        result = learner.learn_single(rec.demo, sub_task(task, first, last, rec.subtask))
        out.append(StepResult(rec, first, last, result, motions_of(result, first) if result.success else []))
    return out


def expectations_with_steps(expectations: Sequence[MotionExpectation], steps: Sequence[StepResult],
                            min_share: float = 0.6) -> list[MotionExpectation]:
    """Fill what the words leave open from the steps' motions.

    direction: the demonstrated net direction, when the primitive's path went mostly
    that way (net displacement ≥ ``min_share`` of the path) and the words name none;
    scale: "fine" when its peak speed stayed below twice V̄ of its recording, "gross"
    when it exceeded four times V̄, and the words do not say.
    """
    out = list(expectations)
    for step in steps:
        for mo in step.motions:
            e = out[mo.primitive]
            dist = float(np.linalg.norm(mo.displacement))
            if e.direction is None and mo.path_length > 0 and dist >= min_share * mo.path_length:
                e = replace(e, direction=tuple(float(v) for v in mo.displacement / dist))
            if e.scale is None and mo.peak_speed_ratio > 0:
                if mo.peak_speed_ratio < 2.0:
                    e = replace(e, scale="fine")
                elif mo.peak_speed_ratio > 4.0:
                    e = replace(e, scale="gross")
            out[mo.primitive] = e
    return out


def step_hints(steps: Sequence[StepResult], spans, cumulative_distance: np.ndarray,
               t: np.ndarray) -> list[tuple[str, float]]:
    """(primitive name, time) ends inside the whole demonstration, from the steps' path fractions.

    ``spans`` are the whole demonstration's primitive spans of a first assignment; the
    span of each step's subtask is divided at the same fractions of path length.
    """
    out = []
    for step in steps:
        if not step.motions or step.last >= len(spans):
            continue
        t0, t1 = spans[step.first].start, spans[step.last].end
        i0, i1 = int(np.searchsorted(t, t0)), int(min(np.searchsorted(t, t1), len(t) - 1))
        d0, d1 = cumulative_distance[i0], cumulative_distance[i1]
        acc = 0.0
        for mo in step.motions[:-1]:
            acc += mo.path_fraction
            k = int(np.searchsorted(cumulative_distance, d0 + acc * (d1 - d0)))
            out.append((spans[mo.primitive].primitive, float(t[min(k, len(t) - 1)])))
        out.append((spans[step.last].primitive, float(t1)))
    return out

