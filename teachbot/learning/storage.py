"""A learned task as the robot keeps it (§4.1, Fig 4-3 "TASK"): what practice and execution need.

:class:`LearnedTask` bundles Γ_W with its object and object-oriented frame
trajectories, the blending indices and weights, the engaged objects, the primitive
skills and where each primitive subtask starts on Γ_W, plus the per-sample speed
factors that "move faster/slower" refine. It converts to one float array and a
JSON-able meta dict (``to_arrays``/``from_arrays``) so the knowledge base can keep it
without knowing any of these types. Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.learning.generalization import (
    Blending,
    BlendingIndices,
    DockingPose,
    FrameTrajectory,
    GeneralizedTrajectory,
)

LEARNED_FORMAT = "teachbot-learned-task/1"
POUR_TURNED_BACK_RAD = np.radians(3.0)  # the demonstrated pour counts as turned back within this angle


@dataclass(frozen=True)
class SkillStep:
    """A primitive skill at a sample of Γ_W (§4.1): "close", "open" or "pour"."""

    kind: str
    index: int
    direction: str = "right"  # pour only
    hold_s: float = 0.0  # pour only: demonstrated time from the pour command to "stop pouring"
    resume_index: int | None = None  # pour only: the sample where the demonstrated pour had turned back


@dataclass(frozen=True)
class PrimitiveStretch:
    """The part of Γ_W assigned to one primitive subtask (samples ``start``..``end`` inclusive)."""

    name: str
    start: int
    end: int


@dataclass
class LearnedTask:
    task_name: str
    generalization: GeneralizedTrajectory
    object_names: list[str | None]  # the demonstration's objects, by object index
    engagement_samples: list[int]  # h_k per engagement, as the generalization's frames are ordered
    skills: list[SkillStep]
    primitives: list[PrimitiveStretch]
    speed_factor: np.ndarray  # per sample of Γ_W: multiplies the taught speeds (refined by feedback)
    refinements: int = 0  # corrections baked into this version
    relationships: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.generalization.t)

    def engaged_objects(self) -> list[str]:
        """Names of the objects the task engages, in the order it engages them (no repeats)."""
        out: list[str] = []
        for frame in self.generalization.object_frames:
            idx = frame.object_index
            name = self.object_names[idx] if idx is not None and idx < len(self.object_names) else None
            if name and name not in out:
                out.append(name)
        return out

    def demonstration_poses(self) -> dict[str, tuple[float, ...]]:
        """Where each engaged object stood in the demonstration (its object frame), by name."""
        out: dict[str, tuple[float, ...]] = {}
        for frame in self.generalization.object_frames:
            idx = frame.object_index
            name = self.object_names[idx] if idx is not None and idx < len(self.object_names) else None
            if name and name not in out:
                out[name] = tuple(frame.frame)
        return out

    def primitive_at(self, sample: int) -> str | None:
        for p in self.primitives:
            if p.start <= sample <= p.end:
                return p.name
        return None


# ---------------------------------------------------------------- from a learning result

def _pour_steps(demo, pour_index: int, next_index: int | None) -> SkillStep:
    """Direction, hold time and turn-back sample of a demonstrated pour (§5.2.2).

    From the record's command events when it has them ("start to pour to right", "stop
    pouring"); a missing "stop pouring" is read from the poses: the pour holds while the
    tool stays rolled near its largest angle."""
    t = np.asarray(demo.t, dtype=float)
    t_cmd = float(t[pour_index])
    direction, t_stop = "right", None
    for ev in demo.events:  # the structured commands (``DemoEvent.skill/action/direction``)
        if ev.pour_start and abs(ev.t - t_cmd) < 1.0:
            direction = ev.direction or "right"
        elif ev.pour_stop and ev.t >= t_cmd and t_stop is None:
            t_stop = float(ev.t)
    last = len(t) - 1 if next_index is None else int(next_index)
    base = Rotation.from_quat(demo.pose[pour_index, 3:])
    span = np.arange(pour_index, last + 1)
    angle = (base.inv() * Rotation.from_quat(demo.pose[span, 3:])).magnitude()
    peak = int(np.argmax(angle)) if len(angle) else 0
    if t_stop is None:
        holding = np.nonzero(angle >= angle[peak] - np.radians(2.0))[0] if len(angle) else np.array([0])
        t_stop = float(t[span[int(holding[-1])]])
    hold = max(0.0, t_stop - t_cmd)
    back = [int(span[i]) for i in range(peak, len(span)) if t[span[i]] >= t_stop and angle[i] < POUR_TURNED_BACK_RAD]
    resume = back[0] if back else last
    return SkillStep("pour", pour_index, direction, hold, resume)


def learned_task_from_result(result, spans: list | None = None, relationships: dict | None = None) -> LearnedTask:
    """The keepable task knowledge of a successful LearningResult.

    ``spans`` are the partition the teacher agreed to (``[name, start_s, end_s]``, demonstration
    seconds); by default the learner's own.
    """
    gen = result.generalization
    if gen is None:
        raise TeachbotError("the task has not been generalized, so there is nothing to practise yet.")
    demo = result.demo
    t = np.asarray(demo.t, dtype=float)
    n = len(gen.t)

    def sample(seconds: float) -> int:
        return int(min(n - 1, max(0, np.searchsorted(t, seconds - 1e-9))))

    engagements = [g for g in result.engagements if g.object_index is not None]
    indices = [g.index for g in engagements]
    skills: list[SkillStep] = []
    for j, g in enumerate(engagements):
        if g.kind == "pour":
            skills.append(_pour_steps(demo, g.index, indices[j + 1] if j + 1 < len(indices) else None))
        elif g.kind in ("close", "open"):
            skills.append(SkillStep(g.kind, g.index))
    raw = spans if spans is not None else [[s.primitive, s.start, s.end] for s in result.spans]
    stretches = []
    for name, start, end in raw:
        a, b = sample(float(start)), sample(float(end))
        stretches.append(PrimitiveStretch(str(name), a, max(a, b)))
    rel = dict(relationships if relationships is not None else
               (getattr(result.structure, "relationships", None) or {}))
    return LearnedTask(task_name=result.task.name, generalization=gen,
                       object_names=[o.name for o in demo.objects], engagement_samples=indices,
                       skills=skills, primitives=stretches, speed_factor=np.ones(n), relationships=rel)


# ---------------------------------------------------------------- to and from the knowledge base

def _frame_meta(f: FrameTrajectory) -> dict:
    return {"kind": f.kind, "object_index": f.object_index, "engagement": f.engagement, "frame": list(f.frame)}


def to_arrays(task: LearnedTask) -> tuple[np.ndarray, dict]:
    """One float array (a row per sample of Γ_W) and the meta dict that explains its columns."""
    g = task.generalization
    n = len(g.t)
    blending = g.blending
    l1 = blending.lambda1 if blending is not None else np.zeros(n)
    l2 = blending.lambda2 if blending is not None else np.zeros(n)
    columns = [np.asarray(g.t)[:, None], g.positions, g.quaternions, np.asarray(l1)[:, None],
               np.asarray(l2)[:, None], np.asarray(task.speed_factor)[:, None]]
    for f in (*g.object_frames, *g.oriented_frames):
        columns += [f.positions, f.quaternions]
    array = np.column_stack(columns).astype(float)
    meta = {
        "format": LEARNED_FORMAT,
        "task": task.task_name,
        "samples": n,
        "object_frames": [_frame_meta(f) for f in g.object_frames],
        "oriented_frames": [_frame_meta(f) for f in g.oriented_frames],
        "indices": [vars(ix) for ix in g.indices],
        "docking": [{**vars(d), "docking": list(d.docking), "engaged": list(d.engaged)} for d in g.docking],
        "critical": [list(map(int, c)) for c in g.critical],
        "time_scale": float(g.time_scale),
        "derivative_window": int(g.derivative_window),
        "has_blending": blending is not None,
        "object_names": list(task.object_names),
        "engagement_samples": [int(i) for i in task.engagement_samples],
        "skills": [vars(s) for s in task.skills],
        "primitives": [vars(p) for p in task.primitives],
        "refinements": int(task.refinements),
        "relationships": dict(task.relationships),
    }
    return array, meta


def from_arrays(array: np.ndarray, meta: dict) -> LearnedTask:
    """The inverse of :func:`to_arrays`; a clear error for a record of another kind or shape."""
    if not isinstance(meta, dict) or meta.get("format") != LEARNED_FORMAT:
        raise TeachbotError("the stored task knowledge is not in a format this version understands.")
    a = np.asarray(array, dtype=float)
    frames = list(meta.get("object_frames", [])) + list(meta.get("oriented_frames", []))
    if a.ndim != 2 or a.shape[1] != 11 + 7 * len(frames) or a.shape[0] != meta.get("samples"):
        raise TeachbotError("the stored task knowledge is damaged (its trajectory has the wrong shape).")
    t, pos, quat = a[:, 0], a[:, 1:4], a[:, 4:8]
    l1, l2, speed = a[:, 8], a[:, 9], a[:, 10]
    built = []
    for j, fm in enumerate(frames):
        col = 11 + 7 * j
        built.append(FrameTrajectory(fm["kind"], fm["object_index"], int(fm["engagement"]), tuple(fm["frame"]),
                                     a[:, col:col + 3].copy(), a[:, col + 3:col + 7].copy()))
    k = len(meta.get("object_frames", []))
    gen = GeneralizedTrajectory(
        t=t.copy(), positions=pos.copy(), quaternions=quat.copy(),
        docking=[DockingPose(**{**d, "docking": tuple(d["docking"]), "engaged": tuple(d["engaged"])})
                 for d in meta.get("docking", [])],
        critical=[(int(c[0]), int(c[1])) for c in meta.get("critical", [])],
        object_frames=built[:k], oriented_frames=built[k:],
        indices=[BlendingIndices(**ix) for ix in meta.get("indices", [])],
        blending=Blending(l1.copy(), l2.copy()) if meta.get("has_blending", True) else None,
        time_scale=float(meta.get("time_scale", 1.0)), derivative_window=int(meta.get("derivative_window", 3)))
    return LearnedTask(
        task_name=str(meta.get("task", "")), generalization=gen, object_names=list(meta.get("object_names", [])),
        engagement_samples=[int(i) for i in meta.get("engagement_samples", [])],
        skills=[SkillStep(**s) for s in meta.get("skills", [])],
        primitives=[PrimitiveStretch(**p) for p in meta.get("primitives", [])],
        speed_factor=speed.copy(), refinements=int(meta.get("refinements", 0)),
        relationships=dict(meta.get("relationships", {})))
