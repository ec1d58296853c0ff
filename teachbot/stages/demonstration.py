"""Stages 3 and 4: teaching step by step and demonstrating in whole by teleoperation (§3.2.3, §3.2.4).

Both follow the same pattern: the objects are put in place and explored ("it is
ready", §5.4), the teacher says "teleoperation system follow me", demonstrates
while giving cues ("first step", "next step") and pour commands, and says
"teleoperation system stop following me". The recording goes into the knowledge
base; the robot then asks whether the teacher is satisfied.
"""

from __future__ import annotations

from typing import Any

from teachbot import intents as I
from teachbot.stages.base import Stage, StageContext
from teachbot.stages.robot_part import poll_part, start_part, stop_part


class _TeleoperatedStage(Stage):
    """What stages 3 and 4 share: exploration, following, cues, pouring, satisfaction."""

    expectations = (I.YES_OR_NO,)

    def expecting(self, ctx: StageContext) -> I.Expecting | None:
        m = ctx.memory
        return I.YES_OR_NO if m.explore_offer or m.satisfaction or m.continue_offer else None

    def _robot(self, ctx: StageContext):
        return ctx.robot_side() if ctx.robot_side is not None else None

    def _explore(self, ctx: StageContext) -> bool:
        side = self._robot(ctx)
        if side is None:
            ctx.say("needs_workcell", title=self.title)
            return False
        report = side.explore(ctx.known_features())
        ctx.memory.exploration = report
        named = [o.name for o in report.objects if o.name]
        ctx.say("exploration_report", count=len(report.objects), named=named,
                unnamed=len(report.objects) - len(named))
        unseen = self._unseen_objects(ctx, named, len(report.objects) - len(named))
        ctx.memory.objects_unseen = unseen
        if unseen:
            ctx.say("objects_not_seen", names=unseen)
        return True

    @staticmethod
    def _unseen_objects(ctx: StageContext, named: list[str], unnamed: int) -> list[str]:
        """Objects the task grasps or puts something onto that the exploration did not find,
        when more are missing than objects it found but cannot name yet (those may be them)."""
        if ctx.task_id is None:
            return []
        wanted: list[str] = []
        for node in ctx.kb.task(ctx.task_id).root.primitives():
            slots, hands = node.slots or {}, node.hand_actions or []
            if hands and slots.get("object"):
                wanted.append(slots["object"])
            if "open" in hands and slots.get("target"):
                wanted.append(slots["target"])
        missing = [n for n in dict.fromkeys(wanted) if n not in named]
        return missing if len(missing) > unnamed else []

    def _handle_teleoperation(self, intent: I.Intent, ctx: StageContext) -> bool:
        """Follow/stop/cue/pour handling; True if the intent was one of those."""
        side = self._robot(ctx)
        if isinstance(intent, I.Ready):
            if side is not None and side.following():  # a new look would end the demonstration: ask first
                ctx.memory.explore_offer = True
                ctx.say("ready_while_following")
                return True
            self._explore(ctx)
            return True
        if not isinstance(intent, (I.FollowMe, I.StopFollowing, I.SegmentationCue, I.StartPour, I.StopPour)):
            return False
        if side is None:
            ctx.say("needs_workcell", title=self.title)
            return True
        if isinstance(intent, I.FollowMe):
            explored_now = ctx.memory.exploration is None
            if explored_now:
                self._explore(ctx)
            if ctx.memory.objects_unseen:  # not demonstrated as if they were there
                if not explored_now:
                    ctx.say("objects_not_seen", names=ctx.memory.objects_unseen)
                return True
            resume, ctx.memory.continue_demonstration = ctx.memory.continue_demonstration, False
            verdict = side.follow(resume=resume)
            ctx.say("following" if verdict else "cannot_follow", reason=getattr(verdict, "reason", ""))
        elif isinstance(intent, I.SegmentationCue):
            if not side.following():
                ctx.say("not_following")
            else:
                side.add_cue(intent.text)
                ctx.say("cue_heard")
        elif isinstance(intent, I.StartPour):
            if not side.following():
                ctx.say("not_following")
            else:
                verdict = side.start_pour(intent.direction)
                ctx.say("pouring" if verdict else "cannot_pour", direction=intent.direction,
                        reason=getattr(verdict, "reason", ""))
        elif isinstance(intent, I.StopPour):
            side.stop_pour()
            ctx.say("pour_stopped")
        elif isinstance(intent, I.StopFollowing):
            if not side.following():
                ctx.say("not_following")
                return True
            side.stop_following()
            dropped = side.dropped_hand_poses()
            if dropped:
                ctx.say("hand_poses_dropped", count=dropped)
            record = side.recording()
            if not record or not record["samples"]["t"]:
                ctx.say("nothing_recorded")
                return True
            self._keep(record, ctx)
            ctx.memory.satisfaction = True
            ctx.say("ask_satisfied", seconds=record["samples"]["t"][-1], events=len(record["events"]))
        return True

    def _explore_offer(self, intent: I.Intent, ctx: StageContext) -> bool:
        """The answer to "shall I stop following and look again?"; True if ``intent`` was it. Anything
        else said instead withdraws the question."""
        asked, ctx.memory.explore_offer = ctx.memory.explore_offer, False
        if not asked or not isinstance(intent, (I.Yes, I.No)):
            return False
        if isinstance(intent, I.No):
            ctx.say("following_goes_on")
            return True
        side = self._robot(ctx)
        if side is not None and side.following():
            side.stop_following()
            ctx.say("following_stopped_to_look")
        self._explore(ctx)
        return True

    def _keep(self, record: dict[str, Any], ctx: StageContext) -> None:
        ctx.memory.last_recording = record

    def _satisfaction(self, intent: I.Intent, ctx: StageContext) -> bool | None:
        """The answers after a demonstration: True = keep it, False = not (yet), None = not such an answer."""
        if not isinstance(intent, (I.Yes, I.No)):
            return None
        asked, ctx.memory.satisfaction = ctx.memory.satisfaction, False
        if asked:
            if isinstance(intent, I.Yes):
                return True
            ctx.memory.continue_offer = True
            ctx.say("offer_continue")
            return False
        offered, ctx.memory.continue_offer = ctx.memory.continue_offer, False
        if offered:
            ctx.memory.continue_demonstration = isinstance(intent, I.Yes)
            ctx.say("continue_from_stop" if isinstance(intent, I.Yes) else "demonstrate_again")
            return False
        return None


class DemonstrationStage(_TeleoperatedStage):
    """Stage 4, demonstration in whole (§3.2.4, §7.1.1.3)."""

    name = "demonstration"
    title = "demonstrate task in whole"
    accepts = frozenset({"ready", "follow", "stop_following", "cue", "pour", "stop_pouring", "yes", "no", "you_do"})
    examples = ("it is ready", "teleoperation system follow me", "first step", "next step",
                "start to pour to right", "stop pouring", "teleoperation system stop following me")

    def poll(self, ctx: StageContext) -> str | None:
        poll_part(ctx)  # "you do X": the robot's own part of the demonstration
        return None

    def on_stop(self, ctx: StageContext) -> None:
        stop_part(ctx)

    def leave(self, ctx: StageContext) -> None:
        stop_part(ctx)

    def enter(self, ctx: StageContext) -> None:
        ctx.memory.exploration, ctx.memory.satisfaction = None, False
        ctx.say("demonstration_entered")
        if ctx.robot_side is None:
            ctx.say("needs_workcell", title=self.title)
            return
        ctx.say("exploration_prompt")

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        if self._explore_offer(intent, ctx):
            return None
        answer = self._satisfaction(intent, ctx)
        if answer is True:
            ctx.kb.add_demonstration(ctx.task_id, ctx.memory.last_recording)
            ctx.say("demonstration_kept")
            return "next"
        if answer is False:
            return None
        if isinstance(intent, I.RobotDoes):
            start_part(ctx, intent.name)
            return None
        if isinstance(intent, I.StopFollowing):
            stop_part(ctx)
        if self._handle_teleoperation(intent, ctx):
            return None
        ctx.say("demonstration_what_next")
        return None


class StepwiseStage(_TeleoperatedStage):
    """Stage 3, teaching step by step (§3.2.3, Fig 3-3): "the next subtask is X", then demonstrate X."""

    name = "stepwise"
    title = "teach task step by step"
    accepts = frozenset({"next_subtask", "ready", "follow", "stop_following", "cue", "pour", "stop_pouring", "yes",
                         "no"})
    examples = ("the next subtask is pick up knife", "teleoperation system follow me", "next step",
                "teleoperation system stop following me", "go to the next teaching and learning stage")

    def enter(self, ctx: StageContext) -> None:
        ctx.memory.exploration, ctx.memory.step_subtask = None, None
        ctx.say("stepwise_entered")
        if ctx.robot_side is None:
            ctx.say("needs_workcell", title=self.title)

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        if self._explore_offer(intent, ctx):
            return None
        if isinstance(intent, I.NextSubtaskIs):
            root = ctx.kb.task(ctx.task_id).root
            node = next((n for n in root.walk() if n.name == intent.name), None)
            if node is None:
                ctx.say("unknown_task", name=intent.name)
                return None
            earlier = self._untaught_earlier_sibling(root, node, ctx)
            if earlier is not None:
                ctx.say("teach_in_order", name=node.name, first=earlier.name)
                return None
            ctx.memory.step_subtask = node.id
            ctx.memory.last_task = node.name  # the node the introduction's answers now change (issue 20)
            ctx.say("step_subtask_known", name=node.name, primitive=node.is_primitive,
                    children=[c.name for c in node.children], hand_actions=node.hand_actions or [])
            ctx.say("step_demonstrate", name=node.name)
            return None
        answer = self._satisfaction(intent, ctx)
        if answer is True:
            ctx.kb.add_demonstration(ctx.task_id, ctx.memory.last_recording, node_id=ctx.memory.step_subtask)
            ctx.say("step_kept")
            return None
        if answer is False:
            return None
        if isinstance(intent, (I.Yes, I.No)):
            ctx.say("stepwise_what_next")
            return None
        if isinstance(intent, I.FollowMe) and ctx.memory.step_subtask is None:
            ctx.say("which_subtask_first")
            return None
        if self._handle_teleoperation(intent, ctx):
            return None
        ctx.say("stepwise_what_next")
        return None

    # "If one child of a sequential subtask is taught, all its siblings must be, in order."
    @staticmethod
    def _taught(ctx: StageContext) -> set[int]:
        return {node for node, _ in ctx.kb.demonstration_entries(ctx.task_id) if node is not None}

    def _untaught_earlier_sibling(self, root, node, ctx: StageContext):
        parent = root.parent_of(node.id)
        if parent is None or parent.relationship != "sequential":
            return None
        taught = self._taught(ctx)
        for sibling in parent.children:
            if sibling.id == node.id:
                return None
            if sibling.id not in taught:
                return sibling
        return None

    def may_leave(self, ctx: StageContext) -> bool:
        warned, ctx.memory.stepwise_warned = ctx.memory.stepwise_warned, False
        if ctx.task_id is None or warned:
            return True
        root = ctx.kb.task(ctx.task_id).root
        taught = self._taught(ctx)
        for parent in root.walk():
            if parent.relationship != "sequential" or not parent.children:
                continue
            done = [c for c in parent.children if c.id in taught]
            missing = [c.name for c in parent.children if c.id not in taught]
            if done and missing:
                ctx.memory.stepwise_warned = True
                ctx.say("siblings_missing", parent=parent.name, missing=missing)
                return False
        return True
