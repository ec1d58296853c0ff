"""Stage 1: check and teach background knowledge about objects and tasks (§3.2.1, §7.1.1.1, A.2)."""

from __future__ import annotations

from teachbot import intents as I
from teachbot.knowledge.base import NodeRecord, ObjectRecord, TaskRecord
from teachbot.stages.base import Stage, StageContext
from teachbot.stages.editing import (change_hand_actions, change_objects, describe_node, involved_actions,
                                     involved_hand_actions, involved_objects, rename_node)

_TASK_ATTRIBUTES = {"steps", "actions", "hand_actions", "objects", "goal"}


class BackgroundStage(Stage):
    name = "background"
    title = "checking and teaching background knowledge"
    accepts = frozenset({"yes", "no", "focus", "list_objects", "list_tasks", "ask_about", "ask_attribute",
                         "set_attribute", "name_is", "steps", "hand_actions", "involved_objects", "teach_word",
                         "follow", "stop_following", "ready"})
    examples = ("what objects do you know about", "tell me your knowledge about knife", "tell me its color",
                "switch to tasks", "go to the next teaching and learning stage")
    expectations = (I.YES_OR_NO,)

    def expecting(self, ctx: StageContext) -> I.Expecting | None:
        return I.YES_OR_NO if ctx.memory.background_offer else None

    def enter(self, ctx: StageContext) -> None:
        ctx.memory.background_offer = True
        ctx.say("background_offer")

    # ---------------------------------------------------------------- dispatch
    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        offered, ctx.memory.background_offer = ctx.memory.background_offer, False
        if offered and isinstance(intent, (I.Yes, I.No)):
            if isinstance(intent, I.No):
                return "next"
            ctx.say("background_instructions")
            ctx.say("focus_now", focus=ctx.memory.focus, other=_other(ctx.memory.focus))
            return None
        if isinstance(intent, (I.Yes, I.No)):
            ctx.say("background_what_next")
            return None
        if isinstance(intent, I.SwitchFocus):
            ctx.memory.focus = intent.focus
            ctx.say("focus_now", focus=intent.focus, other=_other(intent.focus))
            return None
        if isinstance(intent, I.ListObjects):
            self._list_objects(ctx)
        elif isinstance(intent, I.ListTasks):
            self._list_tasks(ctx)
        elif isinstance(intent, I.AskAbout):
            self._about(intent.subject, ctx)
        elif isinstance(intent, I.AskAttribute):
            self._ask_attribute(intent, ctx)
        elif isinstance(intent, I.SetAttribute):
            self._set_object_attribute(intent, ctx)
        elif isinstance(intent, I.NameIs):
            self._teach_name(intent, ctx)
        elif isinstance(intent, I.StepsAre):
            ctx.say("cannot_change_steps")
        elif isinstance(intent, I.HandActionsAre):
            self._teach_hand_actions(intent, ctx)
        elif isinstance(intent, I.InvolvedObjectsAre):
            self._teach_objects(intent, ctx)
        elif isinstance(intent, (I.FollowMe, I.StopFollowing)):
            self._point(intent, ctx)
        elif isinstance(intent, I.Ready):
            ctx.say("already_explored")
        elif isinstance(intent, I.TeachWord):
            if intent.word:
                ctx.learn_word(intent.word, intent.category)
                ctx.say("word_learned", word=intent.word, category=intent.category)
            else:
                ctx.say("which_word")
        return None

    def _point(self, intent: I.Intent, ctx: StageContext) -> None:
        """Teleoperating the gripper over an object to ask or teach its name (§3.2.1)."""
        if ctx.robot_side is None:
            ctx.say("no_teleoperation_yet")
            return
        side = ctx.robot_side()
        ctx.memory.pointing = True  # "its name" now means the object under the gripper
        if isinstance(intent, I.FollowMe):
            verdict = side.follow()
            ctx.say("following" if verdict else "cannot_follow", reason=getattr(verdict, "reason", ""))
        else:
            side.stop_following()
            ctx.say("stopped_following")

    # ---------------------------------------------------------------- subjects
    def _subject_kind(self, subject: I.Subject, ctx: StageContext) -> str:
        """"object" or "task": explicit kind, a known name, else the current focus."""
        if subject.kind in ("object", "this"):
            return "object"
        if subject.kind in ("task", "subtask"):
            return "task"
        if subject.name:
            if ctx.kb.get_object(subject.name) is not None:
                return "object"
            if ctx.kb.find_node(subject.name) is not None:
                return "task"
        return "objects" == ctx.memory.focus and "object" or "task"

    def _resolve_object(self, subject: I.Subject, ctx: StageContext) -> ObjectRecord | None:
        if subject.kind == "this":  # "the colour of this object": the one under the gripper
            seen = self._look_under_gripper(ctx)
            if seen is None:
                return None
            if not getattr(seen, "name", None):
                ctx.say("cannot_recognize")
                return None
            subject = I.Subject(name=seen.name)
        name = subject.name or ctx.memory.last_object
        if name is None:
            ctx.say("which_object")
            return None
        record = ctx.kb.get_object(name)
        if record is None:
            ctx.say("unknown_object", name=name)
            return None
        ctx.memory.last_object = record.name
        if subject.name:
            ctx.memory.pointing = False  # talking about a named object again
        return record

    def _resolve_node(self, subject: I.Subject, ctx: StageContext) -> tuple[TaskRecord, NodeRecord] | None:
        name = subject.name or ctx.memory.last_task
        if name is None:
            ctx.say("which_task")
            return None
        found = ctx.kb.find_node(name)
        if found is None:
            ctx.say("unknown_task", name=name)
            return None
        ctx.memory.last_task = found[1].name
        return found

    # ---------------------------------------------------------------- objects
    def _list_objects(self, ctx: StageContext) -> None:
        say_known_objects(ctx)

    def _describe_object(self, obj: ObjectRecord, ctx: StageContext) -> None:
        ctx.say("object_summary", name=obj.name, roles=obj.roles, places=obj.places,
                docking=len(obj.docking_poses), grasping=len(obj.grasping_poses), identifiable=obj.identifiable)

    def _about(self, subject: I.Subject, ctx: StageContext) -> None:
        if self._subject_kind(subject, ctx) == "object":
            obj = self._resolve_object(subject, ctx)
            if obj:
                self._describe_object(obj, ctx)
        else:
            found = self._resolve_node(subject, ctx)
            if found:
                self._describe_node(*found, ctx)

    def _look_under_gripper(self, ctx: StageContext):
        """What the vision agent sees under the gripper (None, after saying why, when nothing)."""
        if ctx.robot_side is None:
            ctx.say("cannot_see_yet")
            return None
        seen = ctx.robot_side().object_under_gripper(ctx.known_features())
        if seen is None:
            ctx.say("nothing_under_gripper")
        return seen

    def _pointed_object(self, ctx: StageContext) -> None:
        """"tell me the name of this object": ask the vision agent what is under the gripper."""
        seen = self._look_under_gripper(ctx)
        if seen is None:
            return
        if getattr(seen, "name", None):
            ctx.memory.last_object = seen.name
            ctx.memory.pointed = seen
            ctx.say("object_name", name=seen.name)
        else:
            ctx.memory.pointed = seen
            ctx.say("cannot_recognize")

    @staticmethod
    def _means_pointed(subject: I.Subject, ctx: StageContext) -> bool:
        """Whether the question is about the object under the gripper: "this object" always; "it" or
        "the object" when the teacher has moved the gripper since an object was last talked about,
        or when no object was talked about yet."""
        if subject.name:
            return False
        if subject.kind == "this":
            return True
        return subject.kind in ("it", "object", None) and (ctx.memory.pointing
                                                           or ctx.memory.last_object is None)

    def _ask_attribute(self, intent: I.AskAttribute, ctx: StageContext) -> None:
        subject = intent.subject
        if intent.attribute == "name" and self._means_pointed(subject, ctx) and \
                (subject.kind == "this" or ctx.memory.focus == "objects"):
            self._pointed_object(ctx)
            return
        kind = "task" if intent.attribute in _TASK_ATTRIBUTES else self._subject_kind(subject, ctx)
        if kind == "task":
            found = self._resolve_node(subject, ctx)
            if found:
                self._answer_task_attribute(intent.attribute, *found, ctx)
            return
        obj = self._resolve_object(subject, ctx)
        if obj is None:
            return
        attr = intent.attribute
        if attr == "name":
            ctx.say("object_name", name=obj.name)
        elif attr == "color":
            ctx.say("object_color", color=obj.color)
        elif attr == "roles":
            ctx.say("object_roles", roles=obj.roles)
        elif attr in ("places", "whereabouts"):
            ctx.say("object_places", places=obj.places)
        elif attr in ("docking_pose", "grasping_pose"):
            count = len(obj.docking_poses if attr == "docking_pose" else obj.grasping_poses)
            ctx.say("object_pose", pose=attr.replace("_", " "), count=count)

    def _set_object_attribute(self, intent: I.SetAttribute, ctx: StageContext) -> None:
        if intent.attribute == "goal":
            found = self._resolve_node(I.Subject(), ctx)
            if found:
                ctx.kb.set_task_goal(found[0].id, intent.value)
                ctx.say("task_goal_changed", goal=intent.value)
            return
        obj = self._resolve_object(intent.subject, ctx)
        if obj is None:
            return
        value: object = intent.value
        if intent.attribute == "places":
            value = [p.strip() for p in intent.value.replace(" and ", ",").split(",") if p.strip()]
        old = ctx.kb.set_object_attribute(obj.name, intent.attribute, value)
        ctx.say("object_attribute_changed", attribute=intent.attribute, old=old, new=value)

    def _teach_name(self, intent: I.NameIs, ctx: StageContext) -> None:
        pointed, ctx.memory.pointed = ctx.memory.pointed, None
        focus_tasks = ctx.memory.focus == "tasks"
        if intent.kind in ("task", "subtask") or (intent.kind is None and focus_tasks and pointed is None):
            found = self._resolve_node(I.Subject(), ctx)
            if found:
                rename_node(ctx, found[0].id, found[1], intent.name)
            return
        if pointed is not None:
            features = [ctx.robot_side().features_of(pointed)]
            existed = ctx.kb.get_object(intent.name) is not None
            if existed and (old := ctx.kb.get_object(intent.name).features):
                features = (old if isinstance(old, list) else [old]) + features  # one more view of it
            ctx.kb.set_object_attribute(intent.name, "features", features)
            ctx.kb.set_object_attribute(intent.name, "identifiable", True)
            ctx.learn_word(intent.name, "object")
            ctx.memory.last_object = intent.name
            ctx.say("object_learned", name=intent.name, existed=existed)
            return
        obj = self._resolve_object(I.Subject(), ctx)
        if obj is None:
            return
        if ctx.kb.get_object(intent.name) is not None:
            ctx.say("name_taken", name=intent.name)
            return
        ctx.kb.rename_object(obj.name, intent.name)
        ctx.learn_word(intent.name, "object")
        ctx.memory.last_object = intent.name
        ctx.say("object_attribute_changed", attribute="name", old=obj.name, new=intent.name)

    # ---------------------------------------------------------------- tasks
    def _list_tasks(self, ctx: StageContext) -> None:
        say_known_tasks(ctx)

    def _describe_node(self, task: TaskRecord, node: NodeRecord, ctx: StageContext) -> None:
        describe_node(ctx, task, node)

    def _answer_task_attribute(self, attr: str, task: TaskRecord, node: NodeRecord, ctx: StageContext) -> None:
        if attr == "steps":
            ctx.say("task_steps", count=len(node.children), children=[c.name for c in node.children])
        elif attr == "name":
            ctx.say("task_name", name=node.name)
        elif attr == "goal":
            ctx.say("task_goal", goal=task.goal if node.parent_id is None else None)
        elif attr == "actions":
            ctx.say("task_actions", actions=involved_actions(node))
        elif attr == "objects":
            ctx.say("task_objects", objects=involved_objects(node))
        elif attr == "hand_actions":
            ctx.say("task_hand_actions", actions=involved_hand_actions(node))
        else:
            self._describe_node(task, node, ctx)

    def _teach_hand_actions(self, intent: I.HandActionsAre, ctx: StageContext) -> None:
        found = self._resolve_node(I.Subject(), ctx)
        if found:
            change_hand_actions(ctx, found[0].id, found[1], list(intent.actions))

    def _teach_objects(self, intent: I.InvolvedObjectsAre, ctx: StageContext) -> None:
        """Replace the objects a (sub)task names, in the order they appear in its name."""
        found = self._resolve_node(I.Subject(), ctx)
        if found:
            change_objects(ctx, found[0].id, found[1], tuple(intent.objects))


def _other(focus: str) -> str:
    return "tasks" if focus == "objects" else "objects"


def say_known_objects(ctx: StageContext) -> None:
    """Names the objects the robot knows: those it can identify, then the others (A.1 "what objects do you know")."""
    objects = ctx.kb.objects()
    named = [o.name for o in objects if o.identifiable]
    unnamed = [o.name for o in objects if not o.identifiable]
    ctx.say("objects_known", count=len(named), names=named, other_count=len(unnamed), others=unnamed)


def say_known_tasks(ctx: StageContext) -> None:
    """Names the learned tasks, then the ones whose teaching is unfinished."""
    tasks = ctx.kb.tasks()
    learned = [t.name for t in tasks if t.learned]
    unfinished = [t.name for t in tasks if not t.learned]
    ctx.say("tasks_known", count=len(learned), names=learned, unfinished=unfinished)
