"""What the teacher meant: typed intents produced by the grammar and consumed by the stages.

Every intent has a ``family`` (the name of the grammar rule family it comes from,
``i_<family>`` in the Lark grammar) so a stage can declare which families it
accepts. The ``text`` field keeps the normalized words that were recognized.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal



@dataclass(frozen=True)
class Subject:
    """Who a question or a teaching is about: the current one ("it", "the object"), the one under the
    gripper ("this object", kind "this"), or a named one."""

    kind: Literal["object", "task", "subtask", "it", "this"] | None = None
    name: str | None = None


@dataclass(frozen=True)
class Hearing:
    """How one teacher turn reached the dialogue: typed (certain) or spoken, with the recognizer's confidence.

    ``score`` is the engine's confidence in what it accepted (``Recognition.score``: for PocketSphinx ln(path
    score) per 10 ms frame, 0 is perfect and more negative is worse); ``None`` for typed input. The confirmation
    policy branches on it (``dialogue.confirmation``). ``margin`` is how far that score stood above the threshold
    the recognizer applied to the utterance (``Recognition.score - Recognition.threshold``; the threshold follows
    the utterance's SNR), ``None`` where the engine applied none.
    """

    spoken: bool = False
    score: float | None = None
    margin: float | None = None


TYPED = Hearing()


@dataclass(frozen=True)
class Expecting:
    """What the dialogue waits for next: the intent families (``Intent.family``) that answer the question it
    asked last ("steps" after "how many steps does it have?", "yes" and "no" after a read-back). The speech
    input listens for these first and falls back to everything the stage takes (``speech.SpeechInput.expect``);
    typed input ignores it."""

    families: frozenset[str]


YES_OR_NO = Expecting(frozenset({"yes", "no"}))


@dataclass(frozen=True)
class Intent:
    family: ClassVar[str] = "intent"
    text: str = ""


@dataclass(frozen=True)
class Unparsed(Intent):
    """Nothing in the grammar matched; ``unknown_words`` are words outside the vocabulary."""

    family: ClassVar[str] = "unparsed"
    unknown_words: tuple[str, ...] = ()


@dataclass(frozen=True)
class Greeting(Intent):
    family: ClassVar[str] = "greeting"


@dataclass(frozen=True)
class TeachTask(Intent):
    family: ClassVar[str] = "teach"


@dataclass(frozen=True)
class PerformTask(Intent):
    """"please perform the task X for me", "please perform SUBTASK": ``kind`` is "subtask" when the
    teacher said so, "task" when they said "the task", None when the name alone must tell."""

    family: ClassVar[str] = "perform"
    name: str = ""
    kind: Literal["task", "subtask"] | None = None


@dataclass(frozen=True)
class Yes(Intent):
    family: ClassVar[str] = "yes"


@dataclass(frozen=True)
class No(Intent):
    """A negative answer; ``redo`` marks "no, that is wrong" (undo the last read-back answer)."""

    family: ClassVar[str] = "no"
    redo: bool = False


@dataclass(frozen=True)
class Ready(Intent):
    family: ClassVar[str] = "ready"


@dataclass(frozen=True)
class FollowMe(Intent):
    family: ClassVar[str] = "follow"


@dataclass(frozen=True)
class StopFollowing(Intent):
    family: ClassVar[str] = "stop_following"


@dataclass(frozen=True)
class StartPour(Intent):
    family: ClassVar[str] = "pour"
    direction: Literal["left", "right"] = "right"


@dataclass(frozen=True)
class StopPour(Intent):
    family: ClassVar[str] = "stop_pouring"


@dataclass(frozen=True)
class GoToStage(Intent):
    """Stage navigation (§4.2.5): ``target`` is a stage name, or "next" / "previous"."""

    family: ClassVar[str] = "go_stage"
    target: str = "next"


@dataclass(frozen=True)
class SwitchFocus(Intent):
    family: ClassVar[str] = "focus"
    focus: Literal["objects", "tasks"] = "objects"


@dataclass(frozen=True)
class Help(Intent):
    family: ClassVar[str] = "help"


@dataclass(frozen=True)
class ShowStructure(Intent):
    family: ClassVar[str] = "show_structure"


@dataclass(frozen=True)
class Stop(Intent):
    """Emergency stop: accepted in every stage."""

    family: ClassVar[str] = "stop"


@dataclass(frozen=True)
class Quit(Intent):
    family: ClassVar[str] = "quit"


@dataclass(frozen=True)
class ListObjects(Intent):
    family: ClassVar[str] = "list_objects"


@dataclass(frozen=True)
class ListTasks(Intent):
    family: ClassVar[str] = "list_tasks"


@dataclass(frozen=True)
class AskAbout(Intent):
    family: ClassVar[str] = "ask_about"
    subject: Subject = field(default_factory=Subject)


Attribute = Literal["name", "color", "roles", "places", "docking_pose", "grasping_pose", "steps", "actions",
                    "hand_actions", "objects", "goal", "whereabouts"]


@dataclass(frozen=True)
class AskAttribute(Intent):
    family: ClassVar[str] = "ask_attribute"
    attribute: str = "name"
    subject: Subject = field(default_factory=Subject)


@dataclass(frozen=True)
class SetAttribute(Intent):
    """Teaching an object attribute: colour, functional roles, typical places (free words)."""

    family: ClassVar[str] = "set_attribute"
    attribute: str = "color"
    value: str = ""
    subject: Subject = field(default_factory=Subject)


@dataclass(frozen=True)
class NameIs(Intent):
    """"the [task/subtask/object] name is N", "its name is N", "it is N", "the first subtask is N"."""

    family: ClassVar[str] = "name_is"
    name: str = ""
    kind: Literal["object", "task", "subtask"] | None = None
    ordinal: int | None = None


@dataclass(frozen=True)
class StepsAre(Intent):
    """The number of child steps; 0 for "it is a primitive subtask"."""

    family: ClassVar[str] = "steps"
    count: int = 0


@dataclass(frozen=True)
class HandActionsAre(Intent):
    family: ClassVar[str] = "hand_actions"
    actions: tuple[str, ...] = ()


@dataclass(frozen=True)
class InvolvedObjectsAre(Intent):
    family: ClassVar[str] = "involved_objects"
    objects: tuple[str, ...] = ()


@dataclass(frozen=True)
class Compound(Intent):
    """Several answers in one turn, in the order spoken."""

    family: ClassVar[str] = "compound"
    parts: tuple[Intent, ...] = ()


@dataclass(frozen=True)
class TreeNavigate(Intent):
    family: ClassVar[str] = "tree_nav"
    where: Literal["next", "previous", "child", "parent", "first"] = "next"


@dataclass(frozen=True)
class NextSubtaskIs(Intent):
    family: ClassVar[str] = "next_subtask"
    name: str = ""


@dataclass(frozen=True)
class RobotDoes(Intent):
    """"you do pick up knife" while demonstrating: the robot performs a reused subtask itself, inside
    the recording (issue 20)."""

    family: ClassVar[str] = "you_do"
    name: str = ""


@dataclass(frozen=True)
class InsertStep(Intent):
    """"insert a step after pick up knife" (or before): a new, empty step beside ``anchor``, in any stage."""

    family: ClassVar[str] = "insert_step"
    anchor: str = ""
    where: Literal["after", "before"] = "after"


@dataclass(frozen=True)
class DeleteStep(Intent):
    """"delete the step move up knife": the step and everything below it leave the task, in any stage."""

    family: ClassVar[str] = "delete_step"
    name: str = ""


@dataclass(frozen=True)
class SegmentationCue(Intent):
    family: ClassVar[str] = "cue"
    cue: str = "next step"


@dataclass(frozen=True)
class PauseHere(Intent):
    family: ClassVar[str] = "pause"


@dataclass(frozen=True)
class SegmentationMove(Intent):
    family: ClassVar[str] = "segmentation_move"
    direction: Literal["forward", "backward"] = "forward"


@dataclass(frozen=True)
class AssignSegment(Intent):
    """"the last/next [path] segment should belong to PRIMITIVE"."""

    family: ClassVar[str] = "assign_segment"
    which: Literal["last", "next", "shown"] = "last"
    primitive: str = ""


@dataclass(frozen=True)
class Feedback(Intent):
    """Practice feedback in the tool frame (brief, "Units"): move/turn/roll towards ``direction``."""

    family: ClassVar[str] = "feedback"
    motion: Literal["move", "turn", "roll"] = "move"
    direction: Literal["forward", "backward", "left", "right", "up", "down"] = "forward"


@dataclass(frozen=True)
class SpeedChange(Intent):
    family: ClassVar[str] = "speed"
    faster: bool = True


@dataclass(frozen=True)
class TeachWord(Intent):
    """"WORD is an object" / "it is an action": teaches a word's category; ``word`` None means the pending one."""

    family: ClassVar[str] = "teach_word"
    word: str | None = None
    category: Literal["object", "action", "dir_prep", "modifier", "color"] = "object"


@dataclass(frozen=True)
class Meant(Intent):
    """"I meant X": X replaces the last name given, or the word of the same kind in it (``said`` is X)."""

    family: ClassVar[str] = "meant"
    said: str = ""


ALWAYS_ACCEPTED: frozenset[str] = frozenset({"stop", "help", "go_stage", "show_structure", "quit", "greeting",
                                             "teach", "perform", "insert_step", "delete_step"})
