"""Speech input for the dialogue: the stage's speech grammar, the recognizer, the parse.

``SpeechGrammars`` writes a strict JSGF grammar per stage from the canonical
wordings of ``phrases.CANONICAL`` (or, with ``canonical=False``, generates one
from teachbot's Lark grammar, ``teachbot.grammar``), with the free-text slots (names, colours)
restricted to what can be said there: a task or subtask name in §3.2.2's
syntax, an object word, a colour word, or a name the knowledge base knows.
``SpeechInput`` keeps a recognizer loaded with the grammar of the current stage
and a stop-only grammar, regenerates them when a word is learned, and turns a
recognition into an intent through the same ``parse`` as typed input.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Iterable, Sequence

from teachbot.hardware.audio.base import Recognition, Recognizer
from teachbot.hardware.audio.jsgf import JsgfGrammar, JsgfOptions, lark_to_jsgf

if TYPE_CHECKING:  # pragma: no cover
    from teachbot.grammar import Grammar

STOP_GRAMMAR = "stop"
SAFETY_FAMILIES = ("i_stop",)
FREE_RULE = "free"
NAME_MODIFIERS = ("the", "this", "that", "my")


def _alternatives(phrases) -> str:
    return " | ".join(sorted({" ".join(p.split()) for p in phrases if p.strip()})) or "<VOID>"


def spoken_name_rules(vocabulary) -> dict[str, str]:
    """A compact JSGF form of §3.2.2's name syntax for free-text slots.

    ACTION [DIR_PREP] [MODIFIER] OBJECT [from [MODIFIER] OBJECT] [DIR_PREP [MODIFIER] OBJECT], written as a
    chain so that the recognizer's search graph stays small (the Lark rule ``task_name``, expanded, makes
    decoding many times slower than real time). Number modifiers are left out of speech.
    """
    objects = _alternatives(vocabulary.phrases("object"))
    return {
        "sp_action": _alternatives(vocabulary.phrases("action")),
        "sp_dir_prep": _alternatives(vocabulary.phrases("dir_prep")),
        "sp_object": objects,
        "sp_color": _alternatives(vocabulary.phrases("color")),
        "sp_modifier": _alternatives(NAME_MODIFIERS),
        "sp_name": "<sp_action> [<sp_dir_prep>] [<sp_modifier>] <sp_object> [from [<sp_modifier>] <sp_object>] "
                   "[<sp_dir_prep> [<sp_modifier>] <sp_object>]",
    }


FREE_STAND_INS = ("<sp_name>", "<sp_object>", "<sp_color>")
"""What a free-text slot may be in speech where new names are taught: a name in §3.2.2's syntax, an object,
a colour, or a known name. Elsewhere it is an object, a colour or a known name (``CLOSED_STAND_INS``)."""
CLOSED_STAND_INS = ("<sp_object>", "<sp_color>")
OPEN_NAME_STAGES = ("background", "introduction", None)
"""Stages where the teacher names new tasks and subtasks; the others only use names already known."""


def utterance_families(grammar: "Grammar") -> list[str]:
    """Every top-level family of the grammar (the alternatives of its ``utterance`` rule)."""
    out: list[str] = []
    for rule in grammar.lark.rules:
        if rule.origin.name == "utterance":
            for sym in rule.expansion:
                if not sym.is_term and sym.name.startswith("i_") and sym.name not in out:
                    out.append(sym.name)
    return out


EVERYWHERE = ("i_stop", "i_greeting", "i_teach", "i_yes", "i_no", "i_ready", "i_follow",
              "i_stop_following", "i_go_stage", "i_help", "i_show_structure", "i_quit")
_BACKGROUND = ("i_perform", "i_focus", "i_list_objects", "i_list_tasks", "i_ask_about", "i_ask_attribute", "i_set_attribute",
               "i_name_is", "i_steps", "i_hand_actions", "i_involved_objects", "i_teach_word")
_INTRODUCTION = ("i_name_is", "i_steps", "i_hand_actions", "i_compound", "i_tree_nav", "i_teach_word")
_DEMONSTRATION = ("i_cue", "i_pour", "i_stop_pouring")
_LEARNING = ("i_pause", "i_segmentation_move", "i_assign_segment")
STAGE_FAMILIES: dict[str, tuple[str, ...]] = {
    "greeting": EVERYWHERE + ("i_perform",),
    "background": EVERYWHERE + _BACKGROUND,
    "introduction": EVERYWHERE + _INTRODUCTION,
    "stepwise": EVERYWHERE + ("i_next_subtask",) + _DEMONSTRATION,
    "demonstration": EVERYWHERE + _DEMONSTRATION,
    "learning": EVERYWHERE + _LEARNING,
    "practice": EVERYWHERE + ("i_feedback", "i_speed") + _LEARNING,
}
"""Families each stage listens for in speech (utterances.md), used when the grammar does not say.

"perform the task X" is heard where tasks are talked about (greeting, background): elsewhere its short verbs
("do", "run") and free-text slot soak up short commands such as "move faster"."""


SPEECH_EXCLUDED = ("i_compound", "i_teach_word")
"""Families left out of speech grammars, available to typed input: compound answers ("… three steps and its
name is …") multiply the search graph (decoding slower than real time); teaching a word ("X is an object")
is about a word the recognizer cannot hear yet, and its free-text subject soaks up out-of-grammar speech."""


def families_for(grammar: "Grammar", stage: str | None) -> list[str]:
    """The families a stage listens for: the grammar's ``families_for`` if it has one, else ``STAGE_FAMILIES``.

    ``stage=None`` means every family of the grammar (slow to decode: for tools, not for the dialogue).
    """
    known = utterance_families(grammar)
    if stage is not None and hasattr(grammar, "families_for"):
        found = [f for f in grammar.families_for(stage) if f in known]
        if found and set(found) != set(known):  # "every family" means the stage is not configured there
            return found
    if stage is not None and stage in STAGE_FAMILIES:
        return [f for f in STAGE_FAMILIES[stage] if f in known]
    return known


SPEECH_DROP_WORDS = frozenset({"tele"})
"""Words whose alternatives are left out of speech: "tele operation" sounds exactly like "teleoperation"."""


def speech_options(**changes) -> JsgfOptions:
    """teachbot's strict speech options: ``JsgfOptions`` with ``SPEECH_DROP_WORDS`` dropped."""
    return replace(JsgfOptions(drop_words=SPEECH_DROP_WORDS), **changes)


@dataclass(frozen=True)
class SpeechGrammars:
    """Builds JSGF for the stages from one Lark ``Grammar``; ``names`` are known multi-word names."""

    grammar: Any
    names: tuple[str, ...] = ()
    options: JsgfOptions = field(default_factory=lambda: speech_options())
    canonical: bool = True
    """Stage grammars from ``phrases.CANONICAL`` (strict: one wording per family and a few variants), else
    generated from the whole Lark grammar (every typed variant; measured worse in ``teachbot bench asr``)."""

    def _options(self, open_names: bool = True) -> JsgfOptions:
        rules = {r.origin.name for r in self.grammar.lark.rules}
        dictation = dict(self.options.dictation)
        extra = dict(self.options.extra_rules)
        if FREE_RULE in rules and FREE_RULE not in dictation:
            made = spoken_name_rules(self.grammar.vocabulary)
            stand_ins = FREE_STAND_INS if open_names else CLOSED_STAND_INS
            if not open_names:
                made.pop("sp_name")
                made.pop("sp_action")
                made.pop("sp_dir_prep")
                made.pop("sp_modifier")
            extra = {**made, **extra}
            dictation[FREE_RULE] = list(stand_ins) + [n for n in self.names if n.strip()]
        return replace(self.options, dictation=dictation, extra_rules=extra)

    def for_stage(self, stage: str | None) -> JsgfGrammar:
        families = [f for f in families_for(self.grammar, stage) if f not in SPEECH_EXCLUDED]
        if self.canonical:
            from teachbot.hardware.audio.phrases import build_jsgf

            return build_jsgf(families, self.grammar.vocabulary, names=self.names,
                              open_names=stage in OPEN_NAME_STAGES, name=f"teachbot_{stage or 'all'}")
        return lark_to_jsgf(self.grammar.lark, families, options=self._options(stage in OPEN_NAME_STAGES),
                            name=f"teachbot_{stage or 'all'}")

    def for_families(self, families: Sequence[str]) -> JsgfGrammar:
        return lark_to_jsgf(self.grammar.lark, families, options=self._options(), name="teachbot_custom")

    def stop_only(self) -> JsgfGrammar:
        if self.canonical:
            from teachbot.hardware.audio.phrases import build_jsgf

            return build_jsgf(list(SAFETY_FAMILIES), self.grammar.vocabulary, always=(), name="teachbot_stop")
        return lark_to_jsgf(self.grammar.lark, list(SAFETY_FAMILIES), options=replace(self._options(False), always=()),
                            name="teachbot_stop")

    def with_names(self, names: Iterable[str]) -> "SpeechGrammars":
        merged = tuple(dict.fromkeys([*self.names, *(" ".join(n.lower().split()) for n in names)]))
        return replace(self, names=merged)


@dataclass(frozen=True)
class Understood:
    """A recognition and the intent parsed from it (``None`` when nothing was accepted)."""

    recognition: Recognition
    intent: Any


class SpeechInput:
    """A recognizer kept in step with the dialogue's stage and vocabulary."""

    def __init__(self, grammar: "Grammar", recognizer: Recognizer, *, names: Iterable[str] = (),
                 options: JsgfOptions | None = None) -> None:
        self.grammar = grammar
        self.recognizer = recognizer
        self.grammars = SpeechGrammars(grammar, tuple(names), options or speech_options())
        self.stage: str | None = None
        self._loaded: dict[str, JsgfGrammar] = {}
        stop = self.grammars.stop_only()
        recognizer.set_grammar(stop.text, STOP_GRAMMAR)
        self._loaded[STOP_GRAMMAR] = stop

    def grammar_name(self, stage: str | None) -> str:
        return f"stage_{stage or 'all'}"

    def set_stage(self, stage: str | None) -> JsgfGrammar:
        """Make the stage's grammar active (built on first use)."""
        name = self.grammar_name(stage)
        if name not in self._loaded:
            jsgf = self.grammars.for_stage(stage)
            self.recognizer.set_grammar(jsgf.text, name)
            self._loaded[name] = jsgf
        self.recognizer.use(name)
        self.stage = stage
        return self._loaded[name]

    @property
    def main_grammar(self) -> str:
        return self.grammar_name(self.stage)

    def learn(self, words: Iterable[str] = (), names: Iterable[str] = ()) -> list[str]:
        """Add pronunciations for new words and names; rebuild the loaded grammars. Returns the words added."""
        names = [" ".join(n.lower().split()) for n in names if n.strip()]
        added = self.recognizer.add_words([w.lower() for w in words] + [w for n in names for w in n.split()])
        if names:
            self.grammars = self.grammars.with_names(names)
            stages = [n for n in self._loaded if n != STOP_GRAMMAR]
            self._loaded = {STOP_GRAMMAR: self._loaded[STOP_GRAMMAR]}
            for name in stages:
                stage = name[len("stage_"):]
                jsgf = self.grammars.for_stage(None if stage == "all" else stage)
                self.recognizer.set_grammar(jsgf.text, name)
                self._loaded[name] = jsgf
            if self.stage is not None or stages:
                self.recognizer.use(self.main_grammar)
        return added

    def understand(self, recognition: Recognition) -> Understood:
        if recognition.text is None:
            return Understood(recognition, None)
        return Understood(recognition, self.grammar.parse(recognition.text, self.stage))


def describe_intent(intent: Any) -> str:
    """One line for an intent: its family and its slots (``steps count=3``); ``none`` for no intent."""
    if intent is None:
        return "none"
    import dataclasses

    family = getattr(intent, "family", type(intent).__name__)
    parts = [str(family)]
    if dataclasses.is_dataclass(intent):
        for f in dataclasses.fields(intent):
            if f.name == "text":
                continue
            value = getattr(intent, f.name)
            if value in (None, (), "", False):
                continue
            parts.append(f"{f.name}={_show(value)}")
    return " ".join(parts)


def _show(value: Any) -> str:
    import dataclasses

    if dataclasses.is_dataclass(value):
        inner = [f"{f.name}={_show(getattr(value, f.name))}" for f in dataclasses.fields(value)
                 if getattr(value, f.name) not in (None, (), "")]
        return "(" + ",".join(inner) + ")"
    if isinstance(value, str):
        return repr(value) if " " in value else value
    if isinstance(value, (tuple, list)):
        return "[" + ",".join(_show(v) for v in value) + "]"
    return str(value)
