"""Speech input for the dialogue: the stage's speech grammar in the recognizer, and the parse of what it hears.

``SpeechInput`` keeps a recognizer loaded with the grammar of the current stage (``grammars.SpeechGrammars``)
and a stop-only grammar, regenerates them when a name is learned (the recognizer gives new words a
pronunciation first), and turns a recognition into an intent through the same ``Grammar.parse`` as typed input.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Iterable

from teachbot.hardware.audio.base import Recognition, Recognizer
from teachbot.speech.grammars import OPEN_NAME_STAGES, STOP_GRAMMAR, SpeechGrammars, speech_options
from teachbot.speech.jsgf import JsgfGrammar, JsgfOptions

if TYPE_CHECKING:  # pragma: no cover
    from teachbot.grammar import Grammar


@dataclass(frozen=True)
class ConfirmationEvidence:
    """What a heard "yes" or "no" needs beyond any other sentence: they confirm what the robot is about to keep,
    and a false "yes" costs more than a missed one (the teacher only has to say it again).

    ``min_margin``: how far its score must stand above the threshold the recognizer applied to that utterance
    (``Recognition.score - Recognition.threshold``); ``min_word_share``: the share of the utterance its words
    must take (a short word in a long stretch of noise or of someone else's speech is not an answer). ``None``:
    no such check. Calibrated on the calibration voices only (``teachbot.bench.asr_calibration``;
    ``DEFAULT_CONFIRMATION``)."""

    families: tuple[str, ...] = ("yes", "no")
    min_margin: float | None = None
    min_word_share: float | None = None

    def weak(self, recognition: Recognition, family: str | None) -> bool:
        if family not in self.families:
            return False
        if self.min_margin is not None and recognition.threshold is not None \
                and recognition.score - recognition.threshold < self.min_margin:
            return True
        share = recognition.word_share
        return self.min_word_share is not None and share is not None and share < self.min_word_share


DEFAULT_CONFIRMATION = ConfirmationEvidence(min_margin=0.0005)
"""Measured on the calibration voices only (espeak-ng en-us@150, en-gb@165; floor, 20 and 10 dB SNR; 522 clips,
thresholds of ``pocketsphinx_engine.DEFAULT_MIN_SCORE_BY_SNR``): 36 hypotheses were a "yes" or "no" that was said,
margins -0.00002 to 0.00187 (every "yes" 0.00082 or more); 13 were heard where something else was said, four of
them a "yes" ("it is ready" as "exactly", "that is right", "yeah it is": margins -0.00086 to 0.00001), nine a "no"
("not really", "no undo": up to 0.00102). 0.0005 lets no false "yes" through, keeps every true one, and costs four
true "no" of 18 (-0.00002 to 0.00034); three false "no" stay (0.00053 to 0.00102). The word share was left out: at 10 dB SNR true
answers take 0.15 to 0.37 of the utterance, as false ones do."""


EXPECTED_ALSO: tuple[str, ...] = ("stop", "help")
"""Families the narrow pass always takes beside what is expected: stopping and asking for help (harmless when
misheard; "that is all for today" was the narrow yes/no grammar's best fit for "the task has four steps")."""

DEFAULT_AGAIN_MIN_SCORE_BY_SNR: tuple[tuple[float, float], ...] = ()
"""(SNR dB, threshold) of the stage grammar's second pass (``SecondPass.again``): off. ``choose_second_pass`` on
the calibration voices only (``asr_calibration.SECOND_PASS``) found no threshold at any SNR that took a right
intent more without letting out-of-grammar speech under 95 % rejection or acting on a wrong intent per two right
ones (a first choice, -0.0013 at 10 dB, had counted one-word hypotheses the engine refuses for their share of
the utterance; with that check it took nothing, in the calibration clips and in ``teachbot bench asr``)."""

DEFAULT_EXPECTED_MIN_SCORE_BY_SNR: tuple[tuple[float, float], ...] = ()
"""(SNR dB, threshold) of the narrow pass (``SecondPass.expected``): off, because it did harm where it was
measured. ``choose_second_pass`` on the calibration voices only (``asr_calibration.SECOND_PASS``) chose
``CHOSEN_EXPECTED_MIN_SCORE_BY_SNR``; with it ``teachbot bench asr`` (2026-12-23, load ~3) took one answer to a
question in the calibration clips and one in the held-out clips, both for a wrong intent, and two utterances of
the babble stream ("yeah let us continue" as "yes" while a demonstration question was open, and "what can i say
now"), and nothing right: the narrow grammars fit other speech about as well as the stage grammar, per frame."""

CHOSEN_EXPECTED_MIN_SCORE_BY_SNR: tuple[tuple[float, float], ...] = ((13.4, -0.0016), (23.8, 0.0),
                                                                     (33.3, -0.0025))
"""What ``choose_second_pass`` chose for the narrow pass (calibration voices espeak-ng en-us@150 and en-gb@165,
the fixed corpus and its out-of-grammar sentences, floor, 20 and 10 dB SNR: 522 clips, each refused one under
every expectation of its stage): answers to a question at the floor 21 -> 23 of 28 (one wrong act where something
else than asked was said), at 10 dB one more; out-of-grammar pairs rejected as before. Measured, not taken (see
``DEFAULT_EXPECTED_MIN_SCORE_BY_SNR``)."""


@dataclass(frozen=True)
class SecondPass:
    """What is tried on an utterance the stage grammar refused, on the same audio (``redecode``), in order:

    ``again``: the stage grammar once more, with the cepstral mean of the whole utterance (the live mean of the
    first pass lags behind a voice it has not heard yet), judged with these (SNR dB, threshold) anchors;

    ``expected``: when the dialogue waits for an answer (``SpeechInput.expect``), a grammar of the expected
    families and ``also`` only (generated from the same typed grammar, so every sentence of it is one the stage
    takes), judged with these anchors: a small grammar fits other speech worse.

    An utterance the stage grammar accepts is taken as it is, expected or not: everything sayable in the stage
    stays sayable. Empty anchors: that pass is off."""

    again: tuple[tuple[float, float], ...] = DEFAULT_AGAIN_MIN_SCORE_BY_SNR
    expected: tuple[tuple[float, float], ...] = DEFAULT_EXPECTED_MIN_SCORE_BY_SNR
    also: tuple[str, ...] = EXPECTED_ALSO


@dataclass(frozen=True)
class Understood:
    """A recognition and the intent parsed from it (``None`` when nothing was accepted)."""

    recognition: Recognition
    intent: Any


class SpeechInput:
    """A recognizer kept in step with the dialogue's stage and vocabulary."""

    def __init__(self, grammar: "Grammar", recognizer: Recognizer, *, names: Iterable[str] = (),
                 options: JsgfOptions | None = None, confirmation: ConfirmationEvidence | None = None,
                 second: SecondPass | None = None) -> None:
        self.grammar = grammar
        self.second = second if second is not None else SecondPass()
        self._passes: tuple[Recognition | None, dict] = (None, {})  # the last refused utterance's second passes
        self.expected: frozenset[str] = frozenset()
        self.confirmation = confirmation if confirmation is not None else DEFAULT_CONFIRMATION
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

    def expect(self, families: Iterable[str] | None) -> str | None:
        """Listen first for these intent families (``intents.Expecting.families``) in the current stage; ``None``
        or empty: for everything the stage takes. Returns the narrow grammar's name (``None`` when there is
        none: nothing expected, or none of it taken in this stage)."""
        self.expected = frozenset(families or ())
        return self._narrow_name()

    def narrow_families(self, stage: str | None, expected: Iterable[str]) -> list[str]:
        """The rules (``i_…``) of the narrow grammar: those of the stage's that are expected or always taken."""
        wanted = set(expected)
        if not wanted:
            return []
        wanted |= set(self.second.also)
        return [rule for rule in self.grammars.families(stage) if rule[2:] in wanted]

    def _narrow_name(self) -> str | None:
        rules = self.narrow_families(self.stage, self.expected)
        if not rules or not any(r[2:] in self.expected for r in rules):
            return None
        name = f"expect_{self.stage or 'all'}_" + "_".join(sorted(r[2:] for r in rules if r[2:] in self.expected))
        if name not in self._loaded:
            jsgf = self.grammars.for_families(rules, open_names=self.stage in OPEN_NAME_STAGES)
            self.recognizer.set_grammar(jsgf.text, name)
            self._loaded[name] = jsgf
            if self.main_grammar in self._loaded:  # loading a grammar may have made it the active one
                self.recognizer.use(self.main_grammar)
        return name

    @property
    def main_grammar(self) -> str:
        return self.grammar_name(self.stage)

    def learn(self, words: Iterable[str] = (), names: Iterable[str] = ()) -> list[str]:
        """Add pronunciations for new words and names; rebuild the loaded grammars. Returns the words added."""
        names = [" ".join(n.lower().split()) for n in names if n.strip()]
        added = self.recognizer.add_words([w.lower() for w in words] + [w for n in names for w in n.split()])
        if names:
            self.grammars = self.grammars.with_names(names)
            stages = [n for n in self._loaded if n.startswith("stage_")]
            self._loaded = {STOP_GRAMMAR: self._loaded[STOP_GRAMMAR]}  # narrow ones are rebuilt when next used
            for name in stages:
                stage = name[len("stage_"):]
                jsgf = self.grammars.for_stage(None if stage == "all" else stage)
                self.recognizer.set_grammar(jsgf.text, name)
                self._loaded[name] = jsgf
            if self.stage is not None or stages:
                self.recognizer.use(self.main_grammar)
        return added

    def understand(self, recognition: Recognition) -> Understood:
        """The intent of what was heard; a "yes" or "no" without the evidence ``confirmation`` asks for is
        rejected (``rejected="weak_confirmation"``, no intent)."""
        if recognition.text is None:
            recognition = self._second_pass(recognition)
        if recognition.text is None:
            return Understood(recognition, None)
        intent = self.grammar.parse(recognition.text, self.stage)
        if self.confirmation.weak(recognition, getattr(intent, "family", None)):
            return Understood(replace(recognition, text=None, rejected="weak_confirmation"), None)
        return Understood(recognition, intent)


    def _second_pass(self, recognition: Recognition) -> Recognition:
        """``recognition`` refused by the stage grammar: the first of the ``SecondPass`` passes that accepts
        (``Recognition.second_pass`` names it; the passes' time is added to the first pass's), else
        ``recognition`` itself."""
        redecode = getattr(self.recognizer, "redecode", None)
        if redecode is None or recognition.rejected not in ("low_score", "grammar", "no_hypothesis"):
            return recognition
        passes = []
        if _may_take(self.second.again, recognition.snr_db):
            passes.append(("again", recognition.grammar or self.main_grammar, self.second.again))
        if _may_take(self.second.expected, recognition.snr_db) and self.expected:
            name = self._narrow_name()
            if name is not None:
                passes.append(("expected", name, self.second.expected))
        timings = recognition.timings
        if self._passes[0] is not recognition:  # a new utterance (the same one is asked about again by benches)
            self._passes = (recognition, {})
        done = self._passes[1]
        for kind, name, anchors in passes:
            if (name, anchors) not in done:
                done[(name, anchors)] = redecode(name, min_score_by_snr=anchors)
            result = done[(name, anchors)]
            if result is None:
                break
            timings = replace(timings, decode_s=timings.decode_s + result.timings.decode_s,
                              finalize_s=timings.finalize_s + result.timings.finalize_s)
            if result.text is not None:
                return replace(result, timings=timings, second_pass=kind)
        return replace(recognition, timings=timings)


def _may_take(anchors: tuple[tuple[float, float], ...], snr_db: float | None) -> bool:
    """Whether a pass with these (SNR dB, threshold) anchors can take anything at this SNR (a threshold of 0 or
    more takes nothing: ln score per frame is negative), as the engine interpolates them (held at the ends)."""
    if not anchors:
        return False
    if snr_db is None:
        return min(t for _, t in anchors) < 0.0
    import numpy as np

    xs, ys = zip(*sorted(anchors))
    return float(np.interp(snr_db, xs, ys)) < 0.0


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
