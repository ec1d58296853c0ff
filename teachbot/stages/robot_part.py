""""you do SUBTASK" inside a demonstration (issue 20): the robot performs a reused subtask itself.

The teleoperation hands the arm over and goes on recording; the reused subtask's learned part
(:mod:`teachbot.stages.reuse`) is planned for the setup the demonstration's exploration found
and performed through the same planner, reachability check and performer as practice; each of
its steps is named as it starts, and the robot adds a cue to the recording where each began (the
reused subtask's key events, as votes for the partition, eq. 3-11). The recording marks the
part with ``performed`` events (``action`` start and end). When it is over, the teacher's hand
has the arm again.
"""

from __future__ import annotations

from teachbot.execution.plan import objects_engaged
from teachbot.learning.adaptation import AdaptationError, MissingObjectError
from teachbot.stages.base import StageContext
from teachbot.stages.execution import plan_for_setup
from teachbot.stages.reuse import reused_parts

PART_SPEED = 1.0  # the robot does a learned part at the speed it was taught


def start_part(ctx: StageContext, name: str) -> None:
    side = ctx.robot_side() if ctx.robot_side is not None else None
    if side is None:
        ctx.say("no_workcell")
        return
    if ctx.memory.robot_part is not None:
        ctx.say("already_running")
        return
    teleop_following = side.following() and side.recording() is not None
    if not teleop_following:
        ctx.say("you_do_needs_following", name=name)
        return
    parts = {p.name: p for p in reused_parts(ctx.kb, ctx.task_id)}
    part = parts.get(name)
    if part is None:
        ctx.say("you_do_not_reused", name=name, names=sorted(parts))
        return
    report = ctx.memory.exploration
    detected = list(report.objects) if report is not None else []
    try:
        plan = plan_for_setup(ctx, ctx.task_id, part.learned, detected)
    except MissingObjectError as exc:
        ctx.say("objects_missing", names=[exc.name])
        return
    except AdaptationError as exc:
        ctx.say("cannot_adapt", problem=str(exc))
        return
    check = side.check_part_path(plan.path, plan.skills)
    if not check.ok:
        ctx.say("objects_unreachable", names=objects_engaged(part.learned, plan.path, check.unreachable_critical)
                or ["objects"])
        return
    verdict = side.perform_part(name, plan.path, plan.skills, plan.primitives, PART_SPEED, reachability=check)
    if not verdict:
        ctx.say("cannot_start_run", reason=verdict.reason)
        return
    ctx.memory.robot_part = name
    ctx.say("you_do_started", name=name)


def poll_part(ctx: StageContext) -> None:
    """The robot's part as it goes: its steps named (and cued in the recording), its end."""
    name = ctx.memory.robot_part
    if name is None or ctx.robot_side is None:
        return
    side = ctx.robot_side()
    for event in side.task_events():
        if event.kind == "primitive":
            cued = any(e.get("kind") == "cue" for e in (side.recording() or {}).get("events", []))
            side.add_robot_cue("next step" if cued else "first step", event.t)
            ctx.say("now_doing", name=event.text)
        elif event.kind in ("finished", "refused", "stopped"):
            ctx.memory.robot_part = None
            verdict = side.end_part(name)
            if event.kind == "finished" and verdict:
                ctx.say("you_do_done", name=name)
            else:
                ctx.say("you_do_stopped", name=name, reason=event.text or getattr(verdict, "reason", ""))
            return


def stop_part(ctx: StageContext) -> None:
    """"stop" or "stop following" during the robot's part: it ends there."""
    name, ctx.memory.robot_part = ctx.memory.robot_part, None
    if name is not None and ctx.robot_side is not None:
        ctx.robot_side().end_part(name)
