"""Running a learned task on the current setup (§4.2.6), shared by the practice stage and "perform the task".

:class:`TaskExecution` is the dialogue's side of the Task-Performing Agent: it loads the
learned task from the knowledge base, has the workspace explored, adapts the task path
to what was found (Scheme II unless told otherwise, any-order subtasks in the order the
setup favours), checks it for reachability, starts the run, turns the teacher's timely
feedback into refinements of both the running path and the stored knowledge, and saves
the refined knowledge when the run ends.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.intents import Feedback, SpeedChange
from teachbot.stages.base import StageContext

LEARNED_KIND = "learned_task"
PENDING_KIND = "practice_refinements"  # corrections given since the knowledge was last saved whole


def load_learned(ctx: StageContext, task_id: int):
    """The learned task with every correction the teacher gave since it was last saved (None if not learned)."""
    from teachbot.learning.feedback import Correction, refine_learned
    from teachbot.learning.storage import from_arrays

    stored = ctx.kb.load_array_with_meta(task_id, LEARNED_KIND)
    if stored is None:
        return None
    task = from_arrays(*stored)
    pending = ctx.kb.load_record(task_id, PENDING_KIND) or {}
    for item in pending.get("corrections", [])[max(0, task.refinements - int(pending.get("base", 0))):]:
        w = np.zeros(task.n)
        start = int(item["start"])
        values = np.asarray(item["weights"], dtype=float)[: max(0, task.n - start)]
        w[start:start + len(values)] = values
        corr = Correction(**item["correction"]) if item.get("correction") else None
        refine_learned(task, w, corr, item.get("speed_factor"))
    return task


def save_learned(ctx: StageContext, task_id: int, task) -> None:
    """Keep the (refined) learned task whole: Γ_W, frames, blending, skills, speed factors."""
    from teachbot.learning.storage import to_arrays

    array, meta = to_arrays(task)
    ctx.kb.save_array(task_id, LEARNED_KIND, array, meta=meta)
    ctx.kb.save_record(task_id, PENDING_KIND, {"base": task.refinements, "corrections": []})


@dataclass
class Run:
    """One execution of the learned task on one setup."""

    task_id: int
    task: Any  # LearnedTask, refined as feedback comes in
    path: Any  # TaskPath being followed
    speed: float
    announce: bool
    corrections: int = 0


class TaskExecution:
    def __init__(self) -> None:
        self._policy = None

    # ------------------------------------------------------------------ before a run
    def prepare(self, ctx: StageContext, task_id: int, speed: float, announce: bool) -> Run | None:
        """Explore, adapt, check and start. Says what is wrong and returns None when it cannot run."""
        from teachbot.learning.adaptation import AdaptationError, MissingObjectError

        robot = ctx.robot_side() if ctx.robot_side else None
        if robot is None:
            ctx.say("no_workcell")
            return None
        task = load_learned(ctx, task_id)
        if task is None:
            ctx.say("not_learned_yet")
            return None
        report = robot.explore(ctx.known_features())
        symmetry = {o.name: o.symmetry for o in ctx.kb.objects()}
        found = self._object_frames(task, report.objects, symmetry)
        missing = [name for name in task.engaged_objects() if name not in found]
        if missing:
            ctx.say("objects_missing", names=missing)
            return None
        try:
            path = self._path(task, found, robot.robot_pose(), self._any_order_groups(ctx, task_id, task),
                              scheme=ctx.options.scheme)
        except MissingObjectError as exc:
            ctx.say("objects_missing", names=[exc.name])
            return None
        except AdaptationError as exc:
            ctx.say("cannot_adapt", problem=str(exc))
            return None
        skills = self._skills(task, path)
        check = robot.check_task_path(path, skills)
        if not check.ok:
            names = self._objects_of(task, path, check.unreachable_critical)
            ctx.say("objects_unreachable", names=names)
            return None
        run = Run(task_id, task, path, speed, announce)
        verdict = robot.start_task(path, skills, self._primitives(task, path), speed, reachability=check)
        if not verdict:
            ctx.say("cannot_start_run", reason=verdict.reason)
            return None
        from teachbot.learning.feedback import FeedbackPolicy

        self._policy = FeedbackPolicy()
        return run

    @staticmethod
    def _object_frames(task, detected, symmetry: dict[str, str]) -> dict:
        """The frames of the objects found, made comparable with the demonstration's by what the robot
        knows of each object's symmetry (``symmetry[name]``, from the knowledge base): a rectangle's
        (half_turn) yaw turned by half a turn to the one nearest the taught, a round object's frame
        turned with its direction from the robot (its yaw is arbitrary)."""
        import math

        from teachbot.learning.adaptation import nearest_symmetric, round_frame

        taught = task.demonstration_poses()
        found = {}
        for d in detected:
            if not d.name:
                continue
            pose = tuple(d.pose)
            kind = symmetry.get(d.name, "none")
            if d.name in taught and kind == "half_turn":
                yaw = Rotation.from_quat(taught[d.name][3:]).as_euler("xyz")[2]
                pose = nearest_symmetric(pose, yaw, math.pi)
            elif d.name in taught and kind == "round":
                pose = round_frame(pose, taught[d.name])
            found[d.name] = pose
        return found

    @staticmethod
    def _any_order_groups(ctx: StageContext, task_id: int, task) -> list[list[tuple[int, int]]]:
        """Sample ranges of the children of each any-order subtask, as the teacher confirmed the relationships."""
        from types import SimpleNamespace

        from teachbot.learning.ordering import any_order_blocks
        from teachbot.stages.learning import task_structure

        root = ctx.kb.task(task_id).root
        relationships = {n.name: n.relationship for n in root.walk() if not n.is_primitive}
        if "any_order" not in relationships.values() or len(task.primitives) != len(root.primitives()):
            return []
        spans = [SimpleNamespace(start=float(p.start), end=float(p.end)) for p in task.primitives]
        return any_order_blocks(relationships, spans, np.arange(task.n, dtype=float), task_structure(root))

    #: another order of any-order subtasks must shorten the whole path by this much to be chosen
    REORDER_MARGIN_M, REORDER_MARGIN_FRACTION = 0.05, 0.05

    @classmethod
    def _path(cls, task, objects: dict, robot_pose, groups: list | None = None, scheme: str = "II"):
        """The task path for this setup (§3.3.4); the children of an any-order subtask go in the order
        whose whole adapted path is shortest here (its length, the measure ``bench adaptation``
        reports), if that saves at least 5 cm and 5 %; otherwise in the taught order (the reference
        kept the taught order, §4.2.6)."""
        from teachbot.learning.adaptation import adapt
        from teachbot.learning.ordering import adapt_in_order, shortest_order

        g = task.generalization
        kw = dict(names=task.object_names, scheme=scheme, engagement_samples=task.engagement_samples)
        blocks = groups[0] if groups else None  # one any-order group is reordered (the outermost)
        order = (shortest_order(g, objects, robot_pose, blocks, rotation_weight=0.0, margin_m=cls.REORDER_MARGIN_M,
                                margin_fraction=cls.REORDER_MARGIN_FRACTION, **kw) if blocks else None)
        if order is not None and tuple(order) != tuple(range(len(blocks))):
            path = adapt_in_order(g, objects, robot_pose, blocks, order, **kw)
        else:
            path = adapt(g, objects, robot_pose, **kw)
        source = getattr(path, "source", None)
        if source is None:
            source = np.arange(path.n)
            path.source = source
        factor = np.asarray(task.speed_factor, dtype=float)[np.asarray(source, dtype=int)]
        path.linear_speed = path.linear_speed * factor
        path.angular_speed = path.angular_speed * factor
        return path

    @staticmethod
    def _path_index(path, sample: int) -> int | None:
        hits = np.nonzero(np.asarray(path.source) == int(sample))[0]
        return int(hits[0]) if len(hits) else None

    def _skills(self, task, path) -> list:
        from teachbot.hardware.performer import SkillAction

        out = []
        for s in task.skills:
            at = self._path_index(path, s.index)
            if at is None:
                continue
            resume = self._path_index(path, s.resume_index) if s.resume_index is not None else None
            out.append(SkillAction(index=at, kind=s.kind, direction=s.direction, hold_s=s.hold_s,
                                   resume_index=resume))
        return out

    @staticmethod
    def _primitives(task, path) -> list[tuple[int, str]]:
        """(path index, name) where each primitive subtask starts on ``path``: every point is the
        primitive whose taught samples hold its source sample, and a primitive starts wherever that
        changes, so a reordered path names its subtasks in the order it does them."""
        source = np.asarray(path.source, dtype=int)
        starts = np.array([p.start for p in task.primitives], dtype=int)
        owner = np.clip(np.searchsorted(starts, source, side="right") - 1, 0, len(starts) - 1)
        changes = [0] + [int(i) for i in np.nonzero(np.diff(owner))[0] + 1]
        return [(i, task.primitives[int(owner[i])].name) for i in changes]

    @staticmethod
    def _objects_of(task, path, engagements: list[int]) -> list[str]:
        """Names of the objects engaged at the path's engagements ``engagements`` (their order on this
        path, which an any-order reordering may have changed from the taught one)."""
        names = []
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
        return names or ["objects"]

    # ------------------------------------------------------------------ during a run
    def correct(self, ctx: StageContext, run: Run, intent: Feedback | SpeedChange) -> None:
        """Timely feedback: the running path changes from the next control period on, the knowledge with it."""
        from teachbot.learning.feedback import (
            FeedbackPolicy,
            fade_in,
            offset_poses,
            path_weights,
            refine_learned,
            source_weights,
        )

        robot = ctx.robot_side()
        follower = robot.task_follower()
        if follower is None:
            ctx.say("not_running")
            return
        policy = self._policy or FeedbackPolicy()
        self._policy = policy
        path = run.path
        at = int(follower.progress)
        w = path_weights(path.engagements, path.segment, path.lambda2, at)
        correction, factor = None, None
        if isinstance(intent, Feedback):
            correction = policy.correction(intent.motion, intent.direction, robot.sim_time())
            offset_poses(path.positions, path.quaternions, w, correction.translation, correction.rotation)
        else:
            factor = policy.steps.speed_factor if intent.faster else 1.0 / policy.steps.speed_factor
            scale = np.power(factor, w)
            path.linear_speed = path.linear_speed * scale
            path.angular_speed = path.angular_speed * scale
        robot.task_path_changed()
        source = np.asarray(path.source, dtype=int)
        ws = fade_in(source_weights(w, source, run.task.n), run.task.generalization.t, int(source[at]),
                     policy.steps.fade_in_s)
        refine_learned(run.task, ws, correction, factor)
        self._remember(ctx, run, ws, correction, factor)
        run.corrections += 1
        if correction is not None:
            rotational = correction.motion != "move"
            ctx.say("correction_ack", motion=correction.motion, direction=correction.direction,
                    step=np.degrees(correction.step) if rotational else correction.step * 1000.0,
                    unit="degrees" if rotational else "millimetres")
        else:
            ctx.say("speed_ack", faster=intent.faster)

    @staticmethod
    def _remember(ctx: StageContext, run: Run, ws: np.ndarray, correction, factor) -> None:
        """Each correction is committed at once, so a killed process loses none."""
        nz = np.nonzero(ws > 0)[0]
        if not len(nz):
            return
        start, end = int(nz[0]), int(nz[-1])
        pending = ctx.kb.load_record(run.task_id, PENDING_KIND) or {"base": run.task.refinements - 1,
                                                                     "corrections": []}
        pending["corrections"].append({
            "start": start, "weights": [round(float(v), 5) for v in ws[start:end + 1]],
            "correction": vars(correction) if correction is not None else None,
            "speed_factor": factor})
        ctx.kb.save_record(run.task_id, PENDING_KIND, pending)

    def finish(self, ctx: StageContext, run: Run) -> None:
        """The run is over: the refined knowledge is saved whole (re-generalized, new blending weights)."""
        if run.corrections:
            save_learned(ctx, run.task_id, run.task)
