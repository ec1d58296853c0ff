"""Stage 6: the robot practises the learned task and refines it from timely feedback (§3.3.5, §5.3 step 7).

"it is ready" → the workspace is explored → the task is adapted to it → the first
practice runs at half the taught speed and the robot names each primitive subtask as
it starts; the teacher may correct it at any moment ("move more left", "turn more up",
"move faster", "the next segment should belong to X", "stop here", "stop"). After the
run the refined knowledge is saved and the robot asks whether the performance was
acceptable; once it is, it practises at full speed on new setups, without naming the
subtasks, and finally asks whether the teaching is finished (§8.1.1).

:class:`PerformStage` runs a learned task on request ("please perform the task X for
me"), outside any teaching: full speed, no announcements.
"""

from __future__ import annotations

from dataclasses import dataclass

from teachbot import intents as I
from teachbot.stages.base import Stage, StageContext
from teachbot.execution.learned import has_learned_motion
from teachbot.learning.storage import PrimitiveStretch
from teachbot.stages.learned_parts import needing_demonstration
from teachbot.stages.execution import Run, TaskExecution

HALF_SPEED, FULL_SPEED = 0.5, 1.0


@dataclass
class _State:
    phase: str = "setup"  # setup | running | paused | stopped | acceptable | finished
    speed: float = HALF_SPEED
    runs: int = 0
    run: Run | None = None


class PracticeStage(Stage):
    name = "practice"
    title = "practice task"
    accepts = frozenset({"ready", "yes", "no", "feedback", "speed", "pause", "assign_segment"})
    examples = ("it is ready", "move more left", "turn more up", "move faster", "stop",
                "go to the previous teaching and learning stage")
    memory_key = "practice"  # its field of StageMemory

    def __init__(self, execution: TaskExecution | None = None) -> None:
        self.execution = execution or TaskExecution()

    def state(self, ctx: StageContext) -> _State:
        state = getattr(ctx.memory, self.memory_key)
        if state is None:
            state = _State()
            setattr(ctx.memory, self.memory_key, state)
        return state

    # ------------------------------------------------------------------ stage interface
    def enter(self, ctx: StageContext) -> None:
        setattr(ctx.memory, self.memory_key, _State())
        ctx.say("practice_entered")
        if ctx.task_id is None or not has_learned_motion(ctx.kb, ctx.task_id):
            ctx.say("not_learned_yet")
            return
        changed = needing_demonstration(ctx)
        if changed:
            ctx.say("parts_need_demonstration", parts=changed)
        ctx.say("set_up_objects", again=False)

    def leave(self, ctx: StageContext) -> None:
        state = self.state(ctx)
        if state.phase in ("running", "paused", "stopped") and ctx.robot_side is not None:
            ctx.robot_side().abort_task()
            if state.run is not None:
                self.execution.finish(ctx, state.run)  # the corrections given so far are kept
        setattr(ctx.memory, self.memory_key, None)

    def on_stop(self, ctx: StageContext) -> None:
        """"stop" during a run: the arm holds where it is; "continue" goes on from there, "it is ready"
        starts the task afresh on the setup as it is then (objects a half-done run moved included)."""
        state = self.state(ctx)
        if state.run is not None and state.phase in ("running", "paused"):
            state.phase = "stopped"
            ctx.say("run_stopped")

    def status(self, ctx: StageContext) -> str:
        state = self.state(ctx)
        speed = "half" if state.speed == HALF_SPEED else "full"
        return f"{state.phase}, {speed} speed"

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        state = self.state(ctx)
        if isinstance(intent, I.Ready):
            return self._ready(ctx, state)
        if isinstance(intent, (I.Feedback, I.SpeedChange)):
            if state.phase not in ("running", "paused", "stopped") or state.run is None:
                ctx.say("feedback_needs_run")
                return None
            self.execution.correct(ctx, state.run, intent)
            return None
        if isinstance(intent, I.PauseHere):
            if state.phase != "running":
                ctx.say("feedback_needs_run")
                return None
            ctx.robot_side().pause_task()
            state.phase = "paused"
            ctx.say("paused")
            return None
        if isinstance(intent, I.AssignSegment):
            return self._assign(intent, ctx, state)
        if isinstance(intent, I.Yes):
            return self._yes(ctx, state)
        if isinstance(intent, I.No):
            return self._no(ctx, state)
        return None

    # ------------------------------------------------------------------ what the robot does by itself
    def poll(self, ctx: StageContext) -> str | None:
        """Events of the running task: primitive subtasks starting, the end of the run, a stop.

        Returns the stage to go to, if the end of the run leads elsewhere."""
        state = self.state(ctx)
        if state.run is None or ctx.robot_side is None:
            return None
        target = None
        for event in ctx.robot_side().task_events():
            if state.run is None:
                break
            if event.kind == "primitive" and state.run.announce:
                ctx.say("now_doing", name=event.text)
            elif event.kind == "refused":
                ctx.say("run_refused", reason=event.text)
                target = self._ended(ctx, state, completed=False)
            elif event.kind == "stopped":
                target = self._ended(ctx, state, completed=False)
            elif event.kind == "finished":
                target = self._ended(ctx, state, completed=True)
        return target

    def _ended(self, ctx: StageContext, state: _State, completed: bool) -> str | None:
        run = state.run
        self.execution.finish(ctx, run)
        state.run = None
        if not completed:
            state.phase = "setup"
            ctx.say("run_interrupted", corrections=run.corrections)
            return None
        state.runs += 1
        state.phase = "acceptable"
        ctx.say("run_finished", corrections=run.corrections)
        ctx.say("ask_acceptable")
        return None

    # ------------------------------------------------------------------ teacher turns
    def _restart_after_stop(self, ctx: StageContext, state: _State) -> None:
        """"it is ready" after "stop": the stopped run ends (its corrections kept), the hand puts down
        what it holds and goes back to its start pose, and a new run is prepared below."""
        run, state.run = state.run, None
        if run is not None:
            self.execution.finish(ctx, run)
        done = ctx.robot_side().recover()
        put_down = [d.split(":", 1)[1] for d in done if d.startswith("put_down:")]
        ctx.say("starting_afresh", put_down=put_down, home="start_pose" in done,
                corrections=run.corrections if run is not None else 0)
        state.phase = "setup"

    def _ready(self, ctx: StageContext, state: _State) -> str | None:
        if state.phase == "stopped":
            self._restart_after_stop(ctx, state)
        if state.phase in ("running", "paused"):
            ctx.say("already_running")
            return None
        if ctx.task_id is None:
            ctx.say("no_teaching_yet")
            return None
        run = self.execution.prepare(ctx, ctx.task_id, state.speed, announce=state.speed < FULL_SPEED)
        if run is None:
            state.phase = "setup"
            return None
        state.run = run
        state.phase = "running"
        ctx.say("practice_started", half=state.speed < FULL_SPEED)
        return None

    def _yes(self, ctx: StageContext, state: _State) -> str | None:
        if state.phase in ("paused", "stopped"):
            ctx.robot_side().resume_task()
            state.phase = "running"
            ctx.say("resumed")
            return None
        if state.phase == "acceptable":
            if state.speed < FULL_SPEED:
                state.speed = FULL_SPEED
                state.phase = "setup"
                ctx.say("full_speed_next")
                return None
            state.phase = "finished"
            ctx.say("ask_teaching_finished")
            return None
        if state.phase == "finished":
            ctx.kb.set_learned(ctx.task_id, True)
            return "next"  # the practice stage's next is the end of the teaching
        ctx.say("feedback_needs_run" if state.phase == "setup" else "already_running")
        return None

    def _no(self, ctx: StageContext, state: _State) -> str | None:
        if state.phase == "acceptable":
            state.phase = "setup"
            ctx.say("practise_again", half=state.speed < FULL_SPEED)
            return None
        if state.phase == "finished":
            state.phase = "setup"
            ctx.say("which_stage_or_again")
            return None
        ctx.say("feedback_needs_run")
        return None

    def _assign(self, intent: I.AssignSegment, ctx: StageContext, state: _State) -> str | None:
        """"the last/next segment should belong to X" while practising: re-label that stretch of the task."""
        run = state.run
        if run is None:
            ctx.say("feedback_needs_run")
            return None
        follower = ctx.robot_side().task_follower()
        at = int(run.path.source[int(follower.progress)]) if follower is not None else 0
        stretches = run.task.primitives
        current = next((i for i, p in enumerate(stretches) if p.start <= at <= p.end), len(stretches) - 1)
        j = current + 1 if intent.which == "next" else current
        known = {p.name for p in stretches}
        if intent.primitive not in known or not 0 <= j < len(stretches):
            ctx.say("unknown_primitive", name=intent.primitive, names=sorted(known))
            return None
        p = stretches[j]
        stretches[j] = PrimitiveStretch(intent.primitive, p.start, p.end)
        run.corrections += 1
        ctx.robot_side().note_task_event("correction", intent.text)  # said during the run: in its record
        ctx.say("segment_reassigned", name=intent.primitive)
        return None


class PerformStage(PracticeStage):
    """"please perform the task X for me": the saved task on the current setup, outside any teaching."""

    name = "perform"
    title = "perform task"
    accepts = frozenset({"ready", "feedback", "speed", "pause", "yes", "no"})
    examples = ("it is ready", "stop", "move more left")
    memory_key = "perform"

    def enter(self, ctx: StageContext) -> None:
        setattr(ctx.memory, self.memory_key, _State(speed=FULL_SPEED))  # the manager has asked for the setup

    def _ready(self, ctx: StageContext, state: _State) -> str | None:
        if state.phase == "stopped":
            self._restart_after_stop(ctx, state)
        if state.phase in ("running", "paused"):
            ctx.say("already_running")
            return None
        task_id, span = ctx.memory.perform_task_id, ctx.memory.perform_span
        if task_id is None:
            return "greeting"
        # a subtask on its own names each primitive as it starts, as practice does
        run = self.execution.prepare(ctx, task_id, FULL_SPEED, announce=span is not None, span=span)
        if run is None:
            return None
        state.run, state.phase = run, "running"
        name = ctx.memory.perform_task_name or "the task"
        if span is not None:
            ctx.say("performing_subtask", name=name, task=ctx.kb.task(task_id).name or "a task")
        else:
            ctx.say("performing", name=name)
        return None

    def _ended(self, ctx: StageContext, state: _State, completed: bool) -> str | None:
        run = state.run
        self.execution.finish(ctx, run)
        state.run = None
        state.phase = "setup"
        if not completed:
            ctx.say("run_interrupted", corrections=run.corrections)
            return None
        if run.span is not None:
            ctx.say("performed_subtask", name=ctx.memory.perform_task_name or "the subtask",
                    corrections=run.corrections)
        else:
            ctx.say("performed", corrections=run.corrections)
        return self._back(ctx)

    @staticmethod
    def _back(ctx: StageContext) -> str:
        """Where a performance leads: back to the teaching stage it was asked for in, or the greeting."""
        back, ctx.memory.perform_return = ctx.memory.perform_return, None
        ctx.memory.perform_span = None
        if back is not None and ctx.session is not None:
            ctx.say("back_to_stage", stage=back)
            return back
        return "greeting"

    def _yes(self, ctx: StageContext, state: _State) -> str | None:
        if state.phase in ("paused", "stopped"):
            return super()._yes(ctx, state)
        ctx.say("set_up_objects", again=True)
        return None

    def _no(self, ctx: StageContext, state: _State) -> str | None:
        if ctx.memory.perform_return is not None and ctx.session is not None:
            return self._back(ctx)
        ctx.say("what_can_i_do")
        return "greeting"
