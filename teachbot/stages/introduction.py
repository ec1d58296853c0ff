"""Stage 2: the robot-led introduction of the task structure (§3.2.2, §7.1.1.2, A.2, §5.5).

For each node in depth-first order the robot asks its name, then its number of
steps, then (primitives only) its hand actions. What is still to be asked is
derived from the tree in the knowledge base, so a resumed teaching continues at
the same point without any stored cursor beyond the node last worked on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from teachbot import intents as I
from teachbot.knowledge.base import NodeRecord
from teachbot.stages.base import Stage, StageContext
from teachbot.stages.learned_parts import carry_rename, unmark_needing
from teachbot.stages.naming import name_problem, primitive_target_missing
from teachbot.stages.reuse import Analogy, copy_analogous, copy_reused, find_analogous, find_reusable

# Hand actions proposed from the verb of a primitive's name, for the teacher to confirm.
PROPOSED_HAND_ACTIONS: dict[str, tuple[str, ...]] = {
    "grasp": ("close",), "grab": ("close",), "pick up": ("close",), "pick": ("close",), "take": ("close",),
    "hold": ("close",), "grip": ("close",), "fetch": ("close",), "get": ("close",), "seize": ("close",),
    "put down": ("open",), "drop": ("open",), "put away": ("open",), "put back": ("open",),
    "place": ("open",), "put": ("open",), "release": ("open",), "lay out": ("open",), "set": ("open",),
    "approach": (), "move": (), "lift": (), "carry": (), "bring": (), "pour": (), "tilt": (), "rotate": (),
    "turn": (), "push": (), "pull": (),
}
MAX_STEPS = 20  # steps of one task or subtask: more are grouped into subtasks
MAX_NODES = 200  # nodes of one task tree, so no answer can make a tree too big to teach
RESPONSES_PER_NON_PRIMITIVE = 4  # §5.5: name and steps, each answered and confirmed
RESPONSES_PER_PRIMITIVE = 6  # §5.5: plus the hand actions, answered and confirmed

Answer = tuple[str, object]  # (field, value): ("name", "pick up knife"), ("steps", 0), ("hand", ("close",))


def reference_minimum(root: NodeRecord) -> int:
    """The least number of teacher responses the reference's dialogue needs for this tree (§5.5)."""
    return sum(RESPONSES_PER_PRIMITIVE if n.is_primitive else RESPONSES_PER_NON_PRIMITIVE for n in root.walk())


def introduction_order(root: NodeRecord):
    """The order the robot builds nodes in (A.2): a node, then all its children, then each child's children."""
    yield root

    def families(node: NodeRecord):
        yield from node.children
        for child in node.children:
            yield from families(child)

    yield from families(root)


def missing_field(node: NodeRecord) -> str | None:
    if node.name is None:
        return "name"
    if node.child_count is None:
        return "steps"
    if node.child_count == 0 and node.hand_actions is None:
        return "hand"
    return None


@dataclass
class _IntroState:
    pending: list[Answer] | None = None  # answers read back, awaiting "yes"
    proposed: bool = False  # the pending answer is the robot's own proposal
    undo: list[tuple[int, str, object]] = field(default_factory=list)  # last committed group (adaptive)
    undo_answers: list[Answer] = field(default_factory=list)  # the answers of that group, for "I meant X"
    unknown: dict | None = None  # {"answers": [...], "words": [...]} waiting for a word to be taught
    review: int | None = None  # node the teacher navigated to, awaiting "is this right?"
    asking: tuple[int, str] | None = None  # (node id, field) of the question last asked
    reuse: tuple | None = None  # (node id, answers, LearnedSubtask): "shall I use what I learned?" asked
    #: (node id, its name, its slots): a named node the teacher said "no" to on review, renamed by the next name
    renaming: tuple[int, str, dict | None] | None = None


class IntroductionStage(Stage):
    name = "introduction"
    title = "overall task introduction"
    accepts = frozenset({"yes", "no", "name_is", "steps", "hand_actions", "compound", "tree_nav", "teach_word",
                         "involved_objects", "meant"})
    examples = ("the task name is lay out table", "it has two steps", "it is a primitive subtask",
                "the hand action is close gripper", "go to its parent subtask")

    expectations = (I.YES_OR_NO, I.Expecting(frozenset({"name_is"})), I.Expecting(frozenset({"steps"})),
                    I.Expecting(frozenset({"hand_actions"})))
    """After a read-back or a proposal, "yes" or "no"; after a question, its field's answer (a compound answer,
    a navigation or a taught word is still heard through the stage's whole grammar)."""

    def expecting(self, ctx: StageContext) -> I.Expecting | None:
        state = self._state(ctx)
        if state.pending is not None or state.review is not None or state.reuse is not None:
            return I.YES_OR_NO
        if state.unknown is not None or state.asking is None:
            return None
        return {"name": self.expectations[1], "steps": self.expectations[2],
                "hand": self.expectations[3]}.get(state.asking[1])

    # ---------------------------------------------------------------- helpers
    def _state(self, ctx: StageContext) -> _IntroState:
        if ctx.memory.introduction is None:
            ctx.memory.introduction = _IntroState()
        return ctx.memory.introduction

    def _tree(self, ctx: StageContext) -> NodeRecord:
        return ctx.kb.task(ctx.task_id).root

    def _next_question(self, root: NodeRecord) -> tuple[NodeRecord, str] | None:
        for node in introduction_order(root):
            f = missing_field(node)
            if f is not None:
                return node, f
        return None

    def _responses(self, ctx: StageContext) -> int:
        return ctx.session.responses if ctx.session else 0

    # ---------------------------------------------------------------- stage interface
    def enter(self, ctx: StageContext) -> None:
        ctx.memory.introduction = _IntroState()
        ctx.say("introduction_entered")
        self._ask(ctx)

    def status(self, ctx: StageContext) -> str:
        state = self._state(ctx)
        if state.asking is None or ctx.task_id is None:
            return ""
        node = self._tree(ctx).find(state.asking[0])
        return f"node: {node.name or '(unnamed)'}" if node else ""

    def handle(self, intent: I.Intent, ctx: StageContext) -> str | None:
        state = self._state(ctx)
        ctx.save_progress(responses=self._responses(ctx) + 1)
        if state.unknown is not None and isinstance(intent, (I.TeachWord, I.NameIs)):
            return self._teach_unknown_word(intent, ctx)
        if state.review is not None and isinstance(intent, (I.Yes, I.No)):
            return self._answer_review(isinstance(intent, I.Yes), ctx)
        if state.reuse is not None:
            offer, state.reuse = state.reuse, None
            if isinstance(intent, (I.Yes, I.No)):
                return self._answer_reuse(offer, isinstance(intent, I.Yes), ctx)
        if isinstance(intent, I.Yes):
            if state.pending is None:
                ctx.say("nothing_to_confirm")
                return self._ask(ctx)
            answers, state.pending = state.pending, None
            ctx.confirmation.confirmed()
            self._say_renamed(self._commit(answers, ctx, undoable=False), ctx)
            return self._ask(ctx)
        if isinstance(intent, I.No):
            if state.pending is not None:
                proposed, state.pending, state.proposed = state.proposed, None, False
                ctx.confirmation.rejected(misheard=not proposed)  # a proposal is the robot's guess, not a mishearing
                if proposed:
                    ctx.say("ask_hand_actions")
                    return None
                return self._ask(ctx, again=True)
            if state.undo:
                ctx.confirmation.rejected(misheard=True)  # a read-back answer taken back
                self._undo(ctx)
                return self._ask(ctx, again=True)
            ctx.confirmation.rejected()
            ctx.say("nothing_to_undo")
            return self._ask(ctx)
        if isinstance(intent, I.Meant):
            return self._meant(intent.said, ctx)
        if isinstance(intent, I.TreeNavigate):
            return self._navigate(intent.where, ctx)
        if isinstance(intent, I.TeachWord):
            if intent.word:
                ctx.learn_word(intent.word, intent.category)
                ctx.say("word_learned", word=intent.word, category=intent.category)
            else:
                ctx.say("which_word")
            return None
        answers = self._answers_of(intent)
        if answers is None:
            ctx.say("introduction_expected")
            return self._ask(ctx)
        return self._receive(answers, ctx)

    # ---------------------------------------------------------------- asking
    def _ask(self, ctx: StageContext, again: bool = False) -> str | None:
        state = self._state(ctx)
        root = self._tree(ctx)
        question = self._next_question(root)
        if question is None:
            return self._finish(root, ctx)
        node, f = question
        parent = root.parent_of(node.id)
        kind = "task" if parent is None else "subtask"
        if f == "name" and parent is not None and not again and state.asking != (node.id, f):
            ctx.say("building_step", position=node.position + 1,
                    parent_kind="task" if root.parent_of(parent.id) is None else "subtask", parent=parent.name)
        if state.asking is None and node.name and f != "name":
            ctx.say("at_node", kind=kind, name=node.name)  # first question after entering, e.g. on resume
        state.asking = (node.id, f)
        if ctx.session and ctx.session.cursor_id != node.id:
            ctx.save_progress(cursor_id=node.id)
        if f == "name":
            ctx.say("ask_name", kind=kind)
        elif f == "steps":
            ctx.say("ask_steps", kind=kind)
        else:
            action = (node.slots or {}).get("action")
            proposal = PROPOSED_HAND_ACTIONS.get(action) if action else None
            if proposal is not None and not again:
                state.pending, state.proposed = [("hand", proposal)], True
                ctx.say("propose_hand_actions", actions=list(proposal))
            else:
                ctx.say("ask_hand_actions")
        return None

    # ---------------------------------------------------------------- answers
    @staticmethod
    def _answers_of(intent: I.Intent) -> list[Answer] | None:
        parts = intent.parts if isinstance(intent, I.Compound) else (intent,)
        out: list[Answer] = []
        for part in parts:
            if isinstance(part, I.NameIs):
                out.append(("name", part.name))
            elif isinstance(part, I.StepsAre):
                out.append(("steps", part.count))
            elif isinstance(part, I.HandActionsAre):
                out.append(("hand", tuple(part.actions)))
            else:
                return None
        return out

    def _receive(self, answers: list[Answer], ctx: StageContext) -> str | None:
        state = self._state(ctx)
        state.pending, state.proposed = None, False
        root = self._tree(ctx)
        question = self._next_question(root)
        if question is None:
            return self._finish(root, ctx)
        node, _ = question
        given = dict(answers)
        name = given.get("name", node.name)
        steps = given.get("steps", node.child_count)
        if name is None:
            ctx.say("say_name_first")
            return self._ask(ctx, again=True)
        if "steps" in given and steps > MAX_STEPS:
            ctx.say("too_many_steps", limit=MAX_STEPS)
            return self._ask(ctx, again=True)
        if "steps" in given and sum(1 for _ in root.walk()) - len(node.children) + steps > MAX_NODES:
            ctx.say("too_many_nodes", limit=MAX_NODES)
            return self._ask(ctx, again=True)
        if "hand" in given and steps is None:
            ctx.say("say_steps_first")
            return self._ask(ctx, again=True)
        if "hand" in given and steps != 0:
            ctx.say("hand_actions_only_primitive", name=name)
            return self._ask(ctx, again=True)
        fields = list(given)
        if "name" in fields:
            problem = name_problem(name, steps == 0, ctx)
            if problem == "unknown":
                state.unknown = {"answers": answers, "words": list(ctx.unknown_name_words(name))}
                ctx.say("unknown_word", word=state.unknown["words"][0])
                return None
            if problem is not None:
                return self._ask(ctx, again=True)
        elif "steps" in fields and steps == 0 and name is not None:
            if primitive_target_missing(name, ctx):
                return self._ask(ctx, again=True)
        if "name" in fields and node.id != root.id:
            found = find_reusable(ctx.kb, name, ctx.name_slots(name), ctx.task_id)
            if found is not None:  # learned before: offered, and the answer waits for yes or no
                state.reuse = (node.id, answers, found)
                ctx.say("reuse_offer", name=name, learned=found.node.name, task=found.task.name or "another task",
                        steps=[c.name for c in found.node.children])
                return None
            analogy = find_analogous(ctx.kb, ctx.name_slots(name), ctx.task_id) if "steps" not in given else None
            if analogy is not None:  # the same action on another object: its steps offered as a start
                state.reuse = (node.id, answers, analogy)
                ctx.say("analogy_offer", name=name, learned=analogy.node.name, steps=analogy.step_names(),
                        hands=list(analogy.node.hand_actions or []) if analogy.is_primitive else None)
                return None
        if ctx.confirmation.should_confirm([f for f, _ in answers], ctx.hearing):
            state.pending = answers
            ctx.say("confirm_answers", answers=answers, kind=self._kind(node, root))
            return None
        committed = self._commit(answers, ctx, undoable=True)
        ctx.say("read_back", answers=answers, kind=self._kind(node, root))
        self._say_renamed(committed, ctx)
        return self._ask(ctx)

    @staticmethod
    def _kind(node: NodeRecord, root: NodeRecord) -> str:
        return "task" if node.id == root.id else "subtask"

    def _teach_unknown_word(self, intent: I.Intent, ctx: StageContext) -> str | None:
        state = self._state(ctx)
        pending = state.unknown
        if isinstance(intent, I.NameIs):
            # the teacher gave another name instead of explaining the word
            state.unknown = None
            return self._receive(self._answers_of(intent), ctx)
        word = intent.word or pending["words"][0]
        ctx.learn_word(word, intent.category)
        ctx.say("word_learned", word=word, category=intent.category)
        answers = pending["answers"]
        name = dict(answers)["name"]
        remaining = list(ctx.unknown_name_words(name))
        if remaining and ctx.name_slots(name) is None:
            pending["words"] = remaining
            ctx.say("unknown_word", word=remaining[0])
            return None
        state.unknown = None
        return self._receive(answers, ctx)

    def _commit(self, answers: list[Answer], ctx: StageContext, undoable: bool) -> tuple[bool, bool]:
        """Keep ``answers`` on the node being asked about; (a learned node was renamed, it now needs a
        new demonstration) for :meth:`_say_renamed`."""
        state = self._state(ctx)
        root = self._tree(ctx)
        question = self._next_question(root)
        node = root.find(state.asking[0]) if state.asking else None
        if node is None and question is not None:
            node = question[0]
        if node is None:
            return False, False
        undo = []
        carried = None
        with ctx.kb.transaction():  # the answers of one confirmation are kept together or not at all
            for f, value in answers:
                if f == "name":
                    undo.append((node.id, "name", (node.name, node.slots)))
                    ctx.kb.set_node_name(node.id, value, ctx.name_slots(value))
                    renamed, state.renaming = state.renaming, None
                    if renamed is not None and renamed[0] == node.id and renamed[1] != value:
                        # a renamed node keeps what was learned of it (issue 20, ``learned_parts``)
                        carried = carry_rename(ctx, ctx.task_id, node, renamed[1], renamed[2], value,
                                               ctx.name_slots(value))
                        undo.append((node.id, "renamed", (*renamed[1:], value, carried[1])))
                elif f == "steps":
                    undo.append((node.id, "steps", node.child_count))
                    ctx.kb.set_child_count(node.id, int(value))
                elif f == "hand":
                    undo.append((node.id, "hand", node.hand_actions))
                    ctx.kb.set_hand_actions(node.id, list(value))
            ctx.save_progress(cursor_id=node.id)
        state.undo = undo if undoable else []
        state.undo_answers = list(answers) if undoable else []
        state.proposed = False
        return carried is not None and carried[0], carried is not None and carried[1]

    @staticmethod
    def _say_renamed(committed: tuple[bool, bool], ctx: StageContext) -> None:
        """After a committed rename of a learned node: what became of what was learned of it."""
        learned, needs_demonstration = committed
        if learned:
            ctx.say("renamed_learned", needs_demonstration=needs_demonstration)

    def _meant(self, said: str, ctx: StageContext) -> str | None:
        """"I meant X": X replaces the name last given (still read back, waiting for a word, or just
        committed by the adaptive policy), or the word of its kind in that name; the corrected
        answers then go the way of a new answer (checked, read back or confirmed)."""
        state = self._state(ctx)
        if state.pending is not None and not state.proposed and "name" in dict(state.pending):
            answers, committed = state.pending, False
        elif state.unknown is not None:
            answers, committed = state.unknown["answers"], False
        elif state.undo and "name" in dict(state.undo_answers):
            answers, committed = state.undo_answers, True
        else:
            ctx.say("nothing_meant")
            return self._ask(ctx)
        name = dict(answers)["name"]
        meant = ctx.meant_name(name, said)
        if meant is None:
            ctx.say("meant_does_not_fit", said=said, name=name)
            return None
        if committed:
            self._undo(ctx, quiet=True)
            question = self._next_question(self._tree(ctx))  # the node taken back is asked about again
            state.asking = (question[0].id, question[1]) if question else None
        state.pending, state.unknown = None, None
        return self._receive([(f, meant if f == "name" else v) for f, v in answers], ctx)

    def _undo(self, ctx: StageContext, quiet: bool = False) -> None:
        state = self._state(ctx)
        for node_id, f, old in reversed(state.undo):
            if f == "renamed":  # the learned stretches go back to the old name, the node is renamed again
                name, slots, value, marked = old
                node = self._tree(ctx).find(node_id)
                carry_rename(ctx, ctx.task_id, node, value, ctx.name_slots(value), name, slots)
                if marked:
                    unmark_needing(ctx, name)
                state.renaming = (node_id, name, slots)
            elif f == "name":
                ctx.kb.set_node_name(node_id, old[0], old[1])
            elif f == "steps":
                ctx.kb.set_child_count(node_id, old)
            elif f == "hand":
                ctx.kb.set_hand_actions(node_id, old)
        state.undo, state.undo_answers = [], []
        if not quiet:
            ctx.say("undone")

    def _answer_reuse(self, offer: tuple, yes: bool, ctx: StageContext) -> str | None:
        """Yes: the learned subtask is copied onto the node (structure and learned motion, see
        :mod:`teachbot.stages.reuse`); no: the name is kept and the subtask is introduced afresh."""
        node_id, answers, found = offer
        name = dict(answers)["name"]
        if not yes:
            committed = self._commit(answers, ctx, undoable=True)
            ctx.say("reuse_declined", name=name)
            self._say_renamed(committed, ctx)
            return self._ask(ctx)
        ctx.confirmation.confirmed()
        if isinstance(found, Analogy):
            anchored = copy_analogous(ctx.kb, ctx.task_id, node_id, found, name, ctx.name_slots)
            ctx.save_progress(cursor_id=node_id)
            self._state(ctx).undo = []
            ctx.say("analogy_taken", name=name, steps=found.step_names(), hands=list(found.node.hand_actions or []),
                    learned=found.node.name, anchored=anchored, new_object=found.new_object)
            return self._ask(ctx)
        copy_reused(ctx.kb, ctx.task_id, node_id, found, name, ctx.name_slots(name))
        ctx.save_progress(cursor_id=node_id)
        self._state(ctx).undo = []
        ctx.say("reused", name=name, steps=found.node.child_count or 0, task=found.task.name or "another task")
        return self._ask(ctx)

    # ---------------------------------------------------------------- tree navigation
    def _navigate(self, where: str, ctx: StageContext) -> str | None:
        state = self._state(ctx)
        root = self._tree(ctx)
        here_id = state.review or (state.asking[0] if state.asking else root.id)
        here = root.find(here_id) or root
        parent = root.parent_of(here.id)
        target = None
        if where == "parent":
            target = parent
        elif where in ("child", "first"):
            target = here.children[0] if here.children else None
        elif where in ("next", "previous") and parent is not None:
            i = [c.id for c in parent.children].index(here.id) + (1 if where == "next" else -1)
            target = parent.children[i] if 0 <= i < len(parent.children) else None
        if target is None:
            ctx.say("no_such_node", where=where)
            return None
        state.pending, state.proposed = None, False
        if missing_field(target) == "name":
            state.review = None
            state.asking = (target.id, "name")
            ctx.say("ask_name", kind="subtask" if target.id != root.id else "task")
            return None
        state.review = target.id
        ctx.say("review_node", name=target.name, steps=target.child_count, hand=target.hand_actions,
                kind=self._kind(target, root))
        return None

    def _answer_review(self, ok: bool, ctx: StageContext) -> str | None:
        state = self._state(ctx)
        node_id, state.review = state.review, None
        if ok:
            return self._ask(ctx)
        # redo this node from its name: clear its answers, keeping any children already built
        node = self._tree(ctx).find(node_id)
        if node is not None and node.name:
            state.renaming = (node_id, node.name, node.slots)
        ctx.kb.set_node_name(node_id, None, None)
        state.asking = (node_id, "name")
        ctx.say("ask_name", kind="subtask" if self._tree(ctx).parent_of(node_id) else "task")
        return None

    # ---------------------------------------------------------------- done
    def _finish(self, root: NodeRecord, ctx: StageContext) -> str:
        responses = self._responses(ctx)
        minimum = reference_minimum(root)
        ctx.memory.introduction_result = {"responses": responses, "reference_minimum": minimum}
        ctx.say("introduction_done", name=root.name, responses=responses, minimum=minimum,
                efficiency=minimum / responses if responses else 0.0)
        return "next"
