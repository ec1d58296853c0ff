"""The narrow interface every teaching stage implements, and the context it works in."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from teachbot.intents import TYPED, Expecting, Hearing, Intent
from teachbot.knowledge.base import KnowledgeBase, SessionRecord
from teachbot.stages.robot import Robot


@dataclass
class Options:
    """Run-time options (``--confirm``, transcript ``@option`` lines)."""

    confirm: str = "adaptive"  # always | adaptive
    confirm_streak: int = 2  # adaptive: positive confirmations in a row before reading answers back
    vision_noise: bool = True
    seed: int = 0
    scheme: str = "II"  # blending scheme of practice and execution (§3.3.4): "I" or "II"

    #: run-time options that take a value, and what each accepts (``scene`` is checked by the workcell)
    KNOWN = ("confirm", "vision_noise", "seed", "scheme", "scene")

    def set(self, key: str, value: str) -> None:
        """Set one option from its text (``--confirm``, ``@option key=value``); a bad value raises
        ValueError with a sentence saying what is allowed, and changes nothing."""
        value = value.strip()
        if key == "confirm":
            if value not in ("always", "adaptive"):
                raise ValueError(f"confirm must be always or adaptive, not {value!r}")
            self.confirm = value
        elif key == "vision_noise":
            if value.lower() not in ("on", "off", "true", "false", "1", "0", "yes", "no"):
                raise ValueError(f"vision_noise must be on or off, not {value!r}")
            self.vision_noise = value.lower() in ("on", "true", "1", "yes")
        elif key == "scheme":
            if value not in ("I", "II"):
                raise ValueError(f"scheme must be I or II, not {value!r}")
            self.scheme = value
        elif key == "seed":
            if not value.isdigit() or len(value) > 9:
                raise ValueError(f"seed must be a whole number from 0 to 999999999, not {value!r}")
            self.seed = int(value)
        elif key == "scene":  # laid out by the workcell, which says whether it knows the scene
            if not value:
                raise ValueError("scene needs a scene name or file")
        else:
            raise ValueError(f"there is no option {key!r}; the options are {', '.join(self.KNOWN)}")


@dataclass
class StageMemory:
    """What the stages share in memory during a session; everything confirmed is in the knowledge
    base as well, so losing this (a restart) loses no answer."""

    # check background knowledge
    focus: str = "objects"  # objects | tasks
    background_offer: bool = False  # "do you want to test my background knowledge?" asked
    last_object: str | None = None  # the object talked about last ("its colour")
    last_task: str | None = None
    pointing: bool = False  # the gripper moved since an object was talked about: "its name" is the one under it
    pointed: Any = None  # the object seen under the gripper, waiting for its name
    # greeting, exploration, demonstrations
    resume_offer: int | None = None  # the unfinished teaching offered to be continued (a session id)
    exploration: Any = None  # the latest exploration's report
    objects_unseen: list[str] = field(default_factory=list)  # the task's objects that exploration did not find
    last_recording: dict | None = None  # the demonstration just recorded
    satisfaction: bool = False  # "are you satisfied with the demonstration?" asked
    continue_offer: bool = False  # "do you want to continue the demonstration?" asked
    explore_offer: bool = False  # "it is ready" while following: "shall I stop following and look again?" asked
    continue_demonstration: bool = False  # the next following continues the last recording
    step_subtask: int | None = None  # the node taught step by step
    robot_part: str | None = None  # "you do X": the reused subtask the robot performs inside the demonstration
    stepwise_warned: bool = False
    # each stage's own state (the stage's class says its type)
    introduction: Any = None
    introduction_result: dict | None = None
    learning: Any = None
    learning_record: dict | None = None
    learning_result: Any = None
    learning_done: bool = False  # learned and nothing to confirm: the stage moves on by itself
    practice: Any = None
    perform: Any = None
    # performing a task on request
    perform_task_id: int | None = None
    perform_task_name: str | None = None
    perform_span: Any = None  # a learned subtask performed on its own (learning.subtask.SubtaskSpan)
    perform_return: str | None = None  # the teaching stage to go back to after performing a subtask
    perform_offer: tuple[int, str] | None = None  # "perform X" said in a teaching: asked whether to leave
    #: an utterance with a misspelt word, as the robot thinks it was meant: a "yes" takes it
    spelling_offer: str | None = None


@dataclass
class StageContext:
    """Everything a stage may use; built by the dialogue manager and handed to each call."""

    kb: KnowledgeBase
    options: Options
    say: Callable[..., None]  # say(key, **params): one robot utterance from the wording catalogue
    show: Callable[[Any], None]  # show(renderable): printed only (e.g. the task tree)
    name_slots: Callable[[str], dict | None]  # §3.2.2 slots of a name, None if it breaks the syntax
    unknown_name_words: Callable[[str], tuple[str, ...]]
    learn_word: Callable[[str, str], None]  # learn_word(word, category): stored and added to the grammar
    confirmation: Any = None  # the confirmation policy of the introduction (dialogue.confirmation)
    hearing: Hearing = TYPED  # how the turn being handled reached the dialogue (typed, or spoken and how surely)
    session: SessionRecord | None = None
    robot_side: Callable[[], Robot] | None = None  # the robot (the simulated workcell), made on demand
    memory: StageMemory = field(default_factory=StageMemory)  # in-memory state shared by the stages
    #: why a name breaks the syntax and the nearest one that does not (grammar's NameAdvice)
    name_advice: Callable[[str], Any] = lambda name: None
    #: meant_name(name, said): the name meant by "I meant <said>" after <name>, None if it does not fit
    meant_name: Callable[[str, str], str | None] = lambda name, said: None

    def known_features(self) -> dict[str, list[dict]]:
        """Visual features of the objects the robot can identify, for the vision agent (§4.2.4)."""
        out: dict[str, list[dict]] = {}
        for obj in self.kb.objects():
            if obj.identifiable and obj.features:
                feats = obj.features if isinstance(obj.features, list) else [obj.features]
                out[obj.name] = list(feats)
        return out

    @property
    def task_id(self) -> int | None:
        return self.session.task_id if self.session else None

    def save_progress(self, **changes: Any) -> None:
        """Commit teaching progress now (called after every confirmed answer)."""
        if self.session is None:
            return
        self.kb.update_session(self.session.id, **changes)
        self.session = self.kb.session(self.session.id)


class Stage:
    """A teaching stage: entered, given the intents it accepts one by one, left.

    ``handle`` returns the name of the stage to go to next (or "next"), or None to stay.
    """

    name: str = ""
    title: str = ""
    accepts: frozenset[str] = frozenset()
    examples: tuple[str, ...] = ()  # the few utterances most useful here (§8.1.1)

    def enter(self, ctx: StageContext) -> None:
        ctx.say("stage_entered", title=self.title)

    def handle(self, intent: Intent, ctx: StageContext) -> str | None:
        raise NotImplementedError

    def leave(self, ctx: StageContext) -> None:
        return None

    expectations: tuple[Expecting, ...] = ()
    """Every value ``expecting`` can give (the benchmark measures each)."""

    def expecting(self, ctx: StageContext) -> Expecting | None:
        """What answers the question the stage asked last (``None``: no question is open)."""
        return None

    def examples_for(self, ctx: StageContext) -> tuple[str, ...]:
        """The utterances to suggest now (``examples`` unless what is known changes them)."""
        return self.examples

    def on_stop(self, ctx: StageContext) -> None:
        """The teacher said "stop": the robot has already stopped; the stage may say what comes next."""
        return None

    def may_leave(self, ctx: StageContext) -> bool:
        """False (after saying why) when leaving now would leave the stage's work inconsistent."""
        return True

    def poll(self, ctx: StageContext) -> str | None:
        """What the robot says or does by itself between teacher turns (e.g. while it practises).

        Returns the stage to go to, or None to stay."""
        return None

    def status(self, ctx: StageContext) -> str:
        """A short line for the REPL's toolbar."""
        return ""
