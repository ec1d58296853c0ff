"""Running a learned task on the current setup (§4.2.6), shared by the practice stage and "perform the task".

:class:`TaskExecution` is the dialogue's side of the Task-Performing Agent: it loads the
learned task from the knowledge base, has the workspace explored, plans the run for what
was found (:func:`teachbot.execution.plan.plan_run`, the one planner the benchmark uses
too), checks it for reachability, starts it, turns the teacher's timely feedback into
refinements of both the running path and the stored knowledge, and saves the refined
knowledge when the run ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teachbot.execution.learned import RUN_RECORD, load_learned, remember_correction, save_learned
from teachbot.execution.plan import (RunPlan, any_order_groups, frame_choices, object_frames, objects_engaged,
                                     plan_run)
from teachbot.execution.clearance import footprints
from teachbot.intents import Feedback, SpeedChange
from teachbot.learning.adaptation import AdaptationError, MissingObjectError, TaskPath
from teachbot.learning.feedback import (
    FeedbackPolicy,
    fade_in,
    offset_poses,
    path_weights,
    refine_learned,
    source_weights,
)
from teachbot.learning.storage import LearnedTask
from teachbot.learning.subtask import SubtaskSpan, learned_part, whole_weights
from teachbot.stages.base import StageContext
from teachbot.stages.structure import task_structure


@dataclass
class Run:
    """One execution of the learned task on one setup."""

    task_id: int
    task: LearnedTask  # refined as feedback comes in
    plan: RunPlan
    speed: float
    announce: bool
    corrections: int = 0
    #: a subtask run on its own: the whole learned task its part was cut from, and the part's samples
    whole: LearnedTask | None = None
    span: SubtaskSpan | None = None

    @property
    def path(self) -> TaskPath:
        return self.plan.path


def plan_for_setup(ctx: StageContext, task_id: int, task: LearnedTask, detected,
                   frames: dict | None = None) -> RunPlan:
    """The run of ``task`` for the objects ``detected`` now, as the knowledge base describes them
    (their symmetry, the relationships the teacher confirmed), in the object ``frames`` given
    (default: :func:`object_frames`); raises ``AdaptationError``."""
    if frames is None:
        frames = object_frames(task, detected, {o.name: o.symmetry for o in ctx.kb.objects()})
    missing = [name for name in task.engaged_objects() if name not in frames]
    if missing:
        raise MissingObjectError(missing[0])
    root = ctx.kb.task(task_id).root
    relationships = {n.name: n.relationship for n in root.walk() if not n.is_primitive}
    groups = any_order_groups(task, relationships, task_structure(root))
    return plan_run(task, frames, ctx.robot_side().robot_pose(), groups=groups, scheme=ctx.options.scheme,
                    obstacles=footprints(detected))


def reachable_plan(ctx: StageContext, robot, task_id: int, task: LearnedTask, detected):
    """(plan, reachability) of the first equivalent frame choice (:func:`frame_choices`) whose
    path the arm can follow; the first choice's when none can. Raises ``AdaptationError``."""
    symmetry = {o.name: o.symmetry for o in ctx.kb.objects()}
    first = None
    for frames in frame_choices(task, detected, symmetry):
        plan = plan_for_setup(ctx, task_id, task, detected, frames)
        check = robot.check_task_path(plan.path, plan.skills)
        if check.ok:
            return plan, check
        first = first or (plan, check)
    return first


class TaskExecution:
    def __init__(self) -> None:
        self._policy: FeedbackPolicy | None = None

    # ------------------------------------------------------------------ before a run
    def prepare(self, ctx: StageContext, task_id: int, speed: float, announce: bool,
                span: SubtaskSpan | None = None) -> Run | None:
        """Explore, plan, check and start. Says what is wrong and returns None when it cannot run.

        With ``span`` only that part of the learned task runs (a learned subtask on its own,
        :func:`teachbot.learning.subtask.learned_part`), from wherever the arm is."""
        robot = ctx.robot_side() if ctx.robot_side else None
        if robot is None:
            ctx.say("no_workcell")
            return None
        whole = load_learned(ctx.kb, task_id)
        if whole is None:
            ctx.say("not_learned_yet")
            return None
        try:
            task = learned_part(whole, span) if span is not None else whole
        except AdaptationError as exc:
            ctx.say("cannot_adapt", problem=str(exc))
            return None
        report = robot.explore(ctx.known_features())
        try:
            plan, check = reachable_plan(ctx, robot, task_id, task, report.objects)
        except MissingObjectError as exc:
            found = {d.name for d in report.objects if d.name}
            ctx.say("objects_missing", names=[n for n in task.engaged_objects() if n not in found] or [exc.name])
            return None
        except AdaptationError as exc:
            ctx.say("cannot_adapt", problem=str(exc))
            return None
        if not check.ok:
            ctx.say("objects_unreachable", names=objects_engaged(task, plan.path, check.unreachable_critical)
                    or ["objects"])
            return None
        run = Run(task_id, task, plan, speed, announce, whole=whole if span is not None else None, span=span)
        verdict = robot.start_task(plan.path, plan.skills, plan.primitives, speed, reachability=check)
        if not verdict:
            ctx.say("cannot_start_run", reason=verdict.reason)
            return None
        self._policy = FeedbackPolicy()
        return run

    # ------------------------------------------------------------------ during a run
    def correct(self, ctx: StageContext, run: Run, intent: Feedback | SpeedChange) -> None:
        """Timely feedback: the running path changes from the next control period on, the knowledge with it."""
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
        robot.note_task_event("correction", intent.text)  # the teacher's words, in the run's record
        refine_learned(run.task, ws, correction, factor)
        if run.whole is not None and run.span is not None:  # a subtask's run refines the task it belongs to
            ws = whole_weights(ws, run.span, run.whole.n)
            refine_learned(run.whole, ws, correction, factor)
        remember_correction(ctx.kb, run.task_id, run.whole or run.task, ws, correction, factor)  # committed at once
        run.corrections += 1
        if correction is not None:
            rotational = correction.motion != "move"
            ctx.say("correction_ack", motion=correction.motion, direction=correction.direction,
                    step=np.degrees(correction.step) if rotational else correction.step * 1000.0,
                    unit="degrees" if rotational else "millimetres")
        else:
            ctx.say("speed_ack", faster=intent.faster)

    def finish(self, ctx: StageContext, run: Run) -> None:
        """The run is over: the refined knowledge is saved whole (re-generalized, new blending weights),
        and the run itself is kept (kind ``RUN_RECORD``: what the arm did, the subtasks' start times and
        the teacher's corrections), for datasets of demonstrations and practice."""
        if run.corrections:
            save_learned(ctx.kb, run.task_id, run.whole or run.task)
        record = ctx.robot_side().task_recording() if ctx.robot_side is not None else None
        if record is not None and record["samples"]["t"]:
            ctx.kb.save_record(run.task_id, RUN_RECORD, {**record, "speed": run.speed, "corrections": run.corrections})
