"""Planning one run of a learned task on the current setup (§3.3.4, §4.2.6): one function, :func:`plan_run`.

The objects the exploration found → their frames, made comparable with the demonstration's
by what the robot knows of each object's symmetry (:func:`object_frames`) → the task path
(Scheme II unless told otherwise; the children of an any-order subtask in the order whose
whole path is shortest here, if that saves enough) → the primitive skills and the primitive
subtasks on that path → the taught speeds times the speed factors the teacher's "faster" and
"slower" left. The practice and perform stages and ``bench adaptation`` all plan their runs
here, so what the benchmark measures is what the teacher gets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.execution.clearance import Footprint, clear_path, hand_events_of
from teachbot.execution.performer import SkillAction
from teachbot.learning.adaptation import TaskPath, adapt, nearest_symmetric, round_frame, taught_speeds
from teachbot.learning.ordering import adapt_in_order, any_order_blocks, shortest_order
from teachbot.learning.storage import LearnedTask
from teachbot.learning.task import TaskStructure

Pose = tuple[float, ...]
#: another order of any-order subtasks must shorten the whole path by this much to be chosen
REORDER_MARGIN_M, REORDER_MARGIN_FRACTION = 0.05, 0.02


@dataclass
class RunPlan:
    """What one run does here: the path (n points, ``path.source`` the Γ_W sample of each), the
    skills on it, where each primitive subtask starts, and the order of the any-order children
    (None: as taught)."""

    path: TaskPath
    skills: list[SkillAction]
    primitives: list[tuple[int, str]]  # (path index, primitive name), in execution order
    order: tuple[int, ...] | None = None

    @property
    def length_m(self) -> float:
        """The path's translation length (m): the measure the order is chosen by."""
        p = np.asarray(self.path.positions, dtype=float)
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0


def object_frames(task: LearnedTask, detected: Sequence, symmetry: Mapping[str, str]) -> dict[str, Pose]:
    """The poses of the named objects found, made comparable with the demonstration's by their
    symmetry (``symmetry[name]``: none | half_turn | round, from the knowledge base): a rectangle's
    yaw turned by half a turn to the one nearest the taught, a round object's frame turned with its
    direction from the robot (its yaw is arbitrary)."""
    taught = task.demonstration_poses()
    found: dict[str, Pose] = {}
    for d in detected:
        if not d.name:
            continue
        pose = tuple(float(v) for v in d.pose)
        kind = symmetry.get(d.name, "none")
        if d.name in taught and kind == "half_turn":
            yaw = Rotation.from_quat(taught[d.name][3:]).as_euler("xyz")[2]
            pose = nearest_symmetric(pose, yaw, math.pi)
        elif d.name in taught and kind == "round":
            pose = round_frame(pose, taught[d.name])
        found[d.name] = pose
    return found


#: at most this many frame choices of half-turn symmetric objects are tried for one run
MAX_FRAME_CHOICES = 8


def frame_choices(task: LearnedTask, detected: Sequence, symmetry: Mapping[str, str]) -> list[dict[str, Pose]]:
    """The equivalent frame sets of the objects found, in order of preference: first
    :func:`object_frames` (each rectangle's yaw nearest the taught), then with the engaged
    half-turn symmetric objects turned by the other half turn, one, then two, … at a time.

    The nearest yaw is not always one the arm can follow: a placemat turned by 112° puts the
    taught release 112° away from the robot's side, while the same placemat read the other way
    round asks for 68° to the other side (Lay out Table setup 3). The caller takes the first
    choice whose path is reachable."""
    from itertools import combinations

    first = object_frames(task, detected, symmetry)
    engaged = set(task.engaged_objects())
    turnable = [n for n in first if symmetry.get(n, "none") == "half_turn" and n in engaged]
    out = [first]
    for count in range(1, len(turnable) + 1):
        for names in combinations(turnable, count):
            if len(out) >= MAX_FRAME_CHOICES:
                return out
            turned = dict(first)
            for name in names:
                pose = turned[name]
                yaw = Rotation.from_quat(pose[3:]).as_euler("xyz")[2]
                turned[name] = nearest_symmetric(pose, yaw + math.pi, math.pi)
            out.append(turned)
    return out


def any_order_groups(task: LearnedTask, relationships: Mapping[str, str],
                     structure: TaskStructure) -> list[list[tuple[int, int]]]:
    """Sample ranges of the children of each any-order subtask, as the teacher confirmed the
    relationships (``relationships``: node name → sequential | any_order | optional)."""
    if "any_order" not in relationships.values() or len(task.primitives) != len(structure.primitives):
        return []
    from types import SimpleNamespace

    spans = [SimpleNamespace(start=float(p.start), end=float(p.end)) for p in task.primitives]
    return any_order_blocks(relationships, spans, np.arange(task.n, dtype=float), structure)


def plan_run(task: LearnedTask, objects: Mapping[str, Pose], robot_pose: Sequence[float], *,
             groups: Sequence[Sequence[tuple[int, int]]] = (), scheme: str = "II",
             obstacles: Sequence[Footprint] = ()) -> RunPlan:
    """The run of ``task`` from ``robot_pose`` among ``objects`` (name → pose, from
    :func:`object_frames`). The outermost any-order group of ``groups`` is done in the order whose
    whole adapted path is shortest here, if that saves at least 5 cm and 2 % (else as taught);
    the path is then raised over the ``obstacles`` (every object found, :func:`footprints`) where
    the hand or what it carries would pass too low (:mod:`teachbot.execution.clearance`).
    Raises ``AdaptationError`` (``MissingObjectError``) when the task cannot be adapted."""
    g = task.generalization
    kw = dict(names=task.object_names, scheme=scheme, engagement_samples=task.engagement_samples)
    blocks = list(groups[0]) if groups else None
    order = None
    if blocks:
        chosen = shortest_order(g, objects, robot_pose, blocks, rotation_weight=0.0, margin_m=REORDER_MARGIN_M,
                                margin_fraction=REORDER_MARGIN_FRACTION, **kw)
        order = tuple(chosen) if tuple(chosen) != tuple(range(len(blocks))) else None
    path = adapt_in_order(g, objects, robot_pose, blocks, order, **kw) if order else adapt(g, objects, robot_pose, **kw)
    if getattr(path, "source", None) is None:
        path.source = np.arange(path.n)
    cover_added_rotation(path)
    factor = np.asarray(task.speed_factor, dtype=float)[np.asarray(path.source, dtype=int)]
    path.linear_speed = path.linear_speed * factor
    path.angular_speed = path.angular_speed * factor
    skills = skills_on(task, path)
    if obstacles:
        engaged = {int(h): (objects_engaged(task, path, [k]) or [None])[0] for k, h in enumerate(path.engagements)}
        clear_path(path, hand_events_of(skills, engaged), obstacles)
    return RunPlan(path, skills, primitives_on(task, path), order)


def cover_added_rotation(path: TaskPath) -> None:
    """Let the rotation the adaptation adds take the taught time (``path`` in place).

    The path's angular speeds are Γ_W's, the teacher's. Where the adapted path turns the tool
    more than the teacher did — a start away from the taught one is blended in (λ2), or the
    object-oriented frame, pivoted on where the robot stands now, swings the approach (Scheme
    II) — the follower would pace that turn at the taught ω (about nothing: its floor, 0.1 rad/s
    times the speed scale) and hold the hand's motion back with it: a practice from 10 cm beside
    the taught start crawled at a fifth of the taught speed over its first 10 cm while the path
    yawed 14°. Outside the critical stretches, each step's angular speed is at least the one its
    own turn takes in the step's taught time; critical stretches keep the teacher's."""
    if path.n < 2:
        return
    _, own = taught_speeds(np.asarray(path.t, dtype=float), np.asarray(path.positions, dtype=float),
                           np.asarray(path.quaternions, dtype=float))
    free = ~np.asarray(path.critical, dtype=bool)
    angular = np.asarray(path.angular_speed, dtype=float).copy()
    angular[free] = np.maximum(angular[free], own[free])
    path.angular_speed = angular


def _path_index(path: TaskPath, sample: int) -> int | None:
    hits = np.nonzero(np.asarray(path.source) == int(sample))[0]
    return int(hits[0]) if len(hits) else None


def skills_on(task: LearnedTask, path: TaskPath) -> list[SkillAction]:
    """The learned skills (structured since the teleoperation recorded them) at their path indices."""
    out = []
    for s in task.skills:
        at = _path_index(path, s.index)
        if at is None:
            continue
        resume = _path_index(path, s.resume_index) if s.resume_index is not None else None
        out.append(SkillAction(index=at, kind=s.kind, direction=s.direction, hold_s=s.hold_s, resume_index=resume))
    return out


def primitives_on(task: LearnedTask, path: TaskPath) -> list[tuple[int, str]]:
    """(path index, name) where each primitive subtask starts on ``path``: every point is the
    primitive whose taught samples hold its source sample (the sample two primitives share, the
    end of one and the start of the next, is the earlier one's, so it stays in its any-order block),
    and a primitive starts wherever that changes, so a reordered path names its subtasks in the
    order it does them."""
    source = np.asarray(path.source, dtype=int)
    starts = np.array([p.start for p in task.primitives], dtype=int)
    owner = np.clip(np.searchsorted(starts, source, side="left") - 1, 0, len(starts) - 1)
    changes = [0] + [int(i) for i in np.nonzero(np.diff(owner))[0] + 1]
    return [(i, task.primitives[int(owner[i])].name) for i in changes]


def objects_engaged(task: LearnedTask, path: TaskPath, engagements: Sequence[int]) -> list[str]:
    """Names of the objects engaged at the path's engagements ``engagements`` (their numbers on this
    path, which an any-order reordering may have changed from the taught ones)."""
    names: list[str] = []
    frames = task.generalization.object_frames
    for k in engagements:
        if not 0 <= k < len(path.engagements):
            continue
        sample = int(path.source[path.engagements[k]])
        if sample not in task.engagement_samples:
            continue
        idx = frames[task.engagement_samples.index(sample)].object_index
        name = task.object_names[idx] if idx is not None and idx < len(task.object_names) else None
        if name and name not in names:
            names.append(name)
    return names
