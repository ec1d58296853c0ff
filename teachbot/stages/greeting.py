"""Idle/greeting and the exploration prompt that opens every teaching (A.2, §5.4)."""

from __future__ import annotations

from teachbot import intents as I
from teachbot.execution.learned import has_learned_motion
from teachbot.knowledge.errors import TaskInUse
from teachbot.stages.background import say_known_objects, say_known_tasks
from teachbot.stages.base import Stage, StageContext


class GreetingStage(Stage):
    """Greets, starts a new teaching or offers to resume an unfinished one (§4.2.5)."""

    name = "greeting"
    title = "greeting"
    accepts = frozenset({"greeting", "teach", "yes", "no", "list_tasks", "list_objects"})
    examples = ("hi robot", "I would like to teach you a task")

    def enter(self, ctx: StageContext) -> None:
        ctx.memory.resume_offer = None

    def examples_for(self, ctx: StageContext) -> tuple[str, ...]:
        """Performing is suggested only with a task the robot can perform (one whose motion it learned)."""
        performable = [t.name for t in reversed(ctx.kb.tasks()) if t.learned and has_learned_motion(ctx.kb, t.id)]
        if not performable:
            return self.examples
        return (*self.examples, f"please perform the task {performable[0]} for me")

    expectations = (I.YES_OR_NO,)

    def expecting(self, ctx: StageContext) -> I.Expecting | None:
        return I.YES_OR_NO if ctx.memory.resume_offer is not None else None

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        offer = ctx.memory.resume_offer
        if isinstance(intent, I.Greeting):
            daytime = next((w for w in ("morning", "afternoon", "evening") if w in intent.text.split()), None)
            ctx.say("greeting_daytime" if daytime else "greeting", daytime=daytime)
            return None
        if isinstance(intent, I.TeachTask):
            return self._teach(ctx)
        if isinstance(intent, I.ListTasks):  # asked before deciding what to teach or which task to perform
            say_known_tasks(ctx)
            return None
        if isinstance(intent, I.ListObjects):
            say_known_objects(ctx)
            return None
        if offer is not None and isinstance(intent, I.Yes):
            ctx.memory.resume_offer = None
            session = ctx.kb.session(offer)
            try:  # another teacher on a shared base may have taken it since the offer
                ctx.kb.claim_task(session.task_id)
            except TaskInUse as taken:
                ctx.say("task_in_use", task=taken.task_name or "this task", holder=taken.holder.describe())
                return None
            ctx.session = session
            ctx.say("resuming", stage=ctx.session.stage)
            return ctx.session.stage
        if offer is not None and isinstance(intent, I.No):
            ctx.memory.resume_offer = None
            return self._start_new(ctx)
        if isinstance(intent, (I.Yes, I.No)):
            ctx.say("what_can_i_do")
            return None
        return None

    def _teach(self, ctx: StageContext) -> str | None:
        """The newest unfinished teaching is offered (or, unnamed, carried on); on a shared knowledge
        base one that another teacher is teaching right now is passed over, saying who teaches it."""
        ctx.say("lets_start")
        told = False
        for unfinished in ctx.kb.unfinished_sessions():
            task = ctx.kb.task(unfinished.task_id)
            holder = ctx.kb.task_holder(unfinished.task_id)
            if holder is not None:
                if task.name and not told:
                    ctx.say("task_in_use", task=task.name, holder=holder.describe())
                    told = True
                continue
            if task.name:
                ctx.memory.resume_offer = unfinished.id
                ctx.say("resume_offer", task=task.name)
                return None
            try:
                ctx.kb.claim_task(unfinished.task_id)
            except TaskInUse:  # taken this very moment by another teacher
                continue
            ctx.session = unfinished  # nothing was confirmed in it yet: carry on with it
            return "exploration"
        return self._start_new(ctx)

    def _start_new(self, ctx: StageContext) -> str:
        task = ctx.kb.create_task()
        ctx.kb.claim_task(task.id)  # new: nobody else can hold it yet
        ctx.session = ctx.kb.start_session(task.id, stage="exploration")
        return "exploration"


class ExplorationStage(Stage):
    """The robot asks for the objects to be put in place and explores after "it is ready"."""

    name = "exploration"
    title = "workspace exploration"
    accepts = frozenset({"ready", "yes", "no"})
    examples = ("it is ready", "go to the check background knowledge stage")

    def enter(self, ctx: StageContext) -> None:
        ctx.say("exploration_prompt")

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        if isinstance(intent, I.Ready):
            if ctx.robot_side is None:
                ctx.say("no_vision_exploration")
            else:
                report = ctx.robot_side().explore(ctx.known_features())
                ctx.memory.exploration = report
                named = [o.name for o in report.objects if o.name]
                ctx.say("exploration_report", count=len(report.objects), named=named,
                        unnamed=len(report.objects) - len(named))
            return "background"
        ctx.say("say_ready")
        return None
