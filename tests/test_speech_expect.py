"""Listening for what the dialogue expects next: the stages' hook, the narrow grammar, the second pass."""

from __future__ import annotations

import dataclasses

import pytest

from teachbot import intents as I
from teachbot.hardware.audio.base import Recognition, Timings
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
from test_audio_support import SMALL_JSGF, spoken

STEPS = I.Expecting(frozenset({"steps"}))


def test_the_introduction_says_what_it_waits_for():
    from teachbot.app import build_manager, open_knowledge_base

    manager = build_manager(open_knowledge_base(":memory:"))
    for line in ("hi robot", "i would like to teach you a task", "it is ready", "no"):
        manager.handle_text(line)
    assert manager.current == "introduction"
    assert manager.expecting() == I.Expecting(frozenset({"name_is"}))  # "what is the task's name?"
    manager.handle_text("the task name is lay out table")  # read back: "is this right?"
    assert manager.expecting() == I.Expecting(frozenset({"yes", "no"}))
    manager.handle_text("yes")
    assert manager.expecting() == STEPS  # "how many steps?"
    manager.handle_text("go to the check background knowledge stage")
    assert manager.current == "background"
    assert manager.expecting() == I.YES_OR_NO  # "do you want to test my background knowledge?"
    manager.handle_text("no")  # not now: back to the introduction's open question
    assert manager.current == "introduction" and manager.expecting() == STEPS
    manager.handle_text("go to the practice task stage")
    assert manager.current == "practice" and manager.expecting() is None  # practice asks nothing


def test_every_expectation_is_declared_and_taken_in_its_stage():
    from teachbot.stages.machine import accepted_families, build_stages

    accepted = accepted_families()
    for name, stage in build_stages().items():
        for expecting in stage.expectations:
            assert expecting.families <= accepted[name], (name, expecting)


class _Engine:
    """A recognizer that hands out given results: the first pass's through ``finish``, the second's through
    ``redecode`` (recording what it was asked)."""

    def __init__(self, second: Recognition | None) -> None:
        self.second = second
        self.asked: list[tuple[str, object]] = []
        self.grammars: dict[str, str] = {}
        self.active = ""

    def set_grammar(self, jsgf, name="main"):
        self.grammars[name] = jsgf
        self.active = self.active or name

    def use(self, name):
        self.active = name

    @property
    def active_grammar(self):
        return self.active

    def add_words(self, words):
        return []

    def accepts(self, words, name=None):
        return True

    def redecode(self, name, *, min_score_by_snr=None, min_score=None):
        self.asked.append((name, min_score_by_snr))
        return self.second


@pytest.fixture(scope="module")
def grammar():
    from teachbot.grammar import load_grammar
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()
    return grammar


def _input(grammar, second, again=()):
    from teachbot.speech.understanding import SecondPass, SpeechInput

    engine = _Engine(second)
    speech = SpeechInput(grammar, engine, second=SecondPass(again=again, expected=((20.0, -0.004),)))
    speech.set_stage("introduction")
    return speech, engine


def test_a_refused_utterance_is_decoded_again_through_what_is_expected(grammar):
    heard = Recognition(text="it has two steps", score=-0.0030, hypothesis="it has two steps", threshold=-0.0045,
                        timings=Timings(finalize_s=0.5))
    speech, engine = _input(grammar, heard)
    refused = Recognition(text=None, score=-0.0035, hypothesis="it has two steps", rejected="low_score",
                          threshold=-0.0031, timings=Timings(audio_s=2.0, decode_s=0.2, finalize_s=0.01))
    assert speech.understand(refused).intent is None  # nothing expected: no second pass
    assert engine.asked == []
    speech.expect({"steps"})
    understood = speech.understand(refused)
    assert isinstance(understood.intent, I.StepsAre) and understood.intent.count == 2
    assert engine.asked == [("expect_introduction_steps", ((20.0, -0.004),))]
    assert understood.recognition.second_pass == "expected"
    assert understood.recognition.timings.finalize_s == pytest.approx(0.51)  # the second pass's time counts


def test_an_accepted_utterance_is_taken_as_heard_expected_or_not(grammar):
    speech, engine = _input(grammar, Recognition(text="it has two steps", score=-0.001, threshold=-0.004))
    speech.expect({"steps"})
    nav = Recognition(text="go to its parent subtask", score=-0.002, hypothesis="go to its parent subtask",
                      threshold=-0.0031)
    understood = speech.understand(nav)
    assert understood.intent.family == "tree_nav" and understood.recognition.second_pass is None
    assert engine.asked == []  # everything sayable in the stage stays sayable


def test_a_refusal_of_both_passes_stays_a_refusal_and_a_weak_yes_is_still_weak(grammar):
    speech, engine = _input(grammar, Recognition(text=None, rejected="low_score", score=-0.006, threshold=-0.004))
    speech.expect({"yes", "no"})
    refused = Recognition(text=None, rejected="low_score", score=-0.005, hypothesis="yes", threshold=-0.0031)
    understood = speech.understand(refused)
    assert understood.intent is None and understood.recognition.rejected == "low_score"
    assert len(engine.asked) == 1
    # a narrow "yes" barely over the narrow threshold lacks the confirmation margin
    engine.second = Recognition(text="yes", score=-0.00399, hypothesis="yes", threshold=-0.004, word_share=0.5)
    understood = speech.understand(dataclasses.replace(refused))  # another utterance
    assert understood.intent is None and understood.recognition.rejected == "weak_confirmation"


def test_the_stage_grammar_is_tried_again_before_what_is_expected(grammar):
    refused = Recognition(text=None, rejected="low_score", score=-0.005, hypothesis="move up", threshold=-0.0031,
                          grammar="stage_introduction")
    speech, engine = _input(grammar, Recognition(text=None, rejected="low_score", score=-0.006),
                            again=((20.0, -0.0035),))
    speech.expect({"steps"})
    assert speech.understand(refused).intent is None
    assert [name for name, _ in engine.asked] == ["stage_introduction", "expect_introduction_steps"]
    assert engine.asked[0][1] == ((20.0, -0.0035),)
    engine.asked.clear()
    engine.second = Recognition(text="it has two steps", score=-0.0030, hypothesis="it has two steps",
                                threshold=-0.0035)
    assert speech.understand(refused).intent is None  # the same utterance: its passes are not run again
    assert engine.asked == []
    understood = speech.understand(dataclasses.replace(refused))
    assert understood.intent.family == "steps" and understood.recognition.second_pass == "again"
    assert len(engine.asked) == 1  # the first pass that accepts decides
    speech.expect(None)
    engine.asked.clear()
    speech.understand(dataclasses.replace(refused))
    assert [name for name, _ in engine.asked] == ["stage_introduction"]  # nothing expected: that pass only


@pytest.fixture(scope="module")
def two() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer(PocketSphinxConfig(accent_voices=()))
    rec.set_grammar(SMALL_JSGF, "all")
    steps = "#JSGF V1.0;\ngrammar steps;\npublic <steps> = the (task | subtask) has (two | three | four) subtasks;\n"
    rec.set_grammar(steps, "steps")
    return rec


def test_the_engine_decodes_the_last_utterance_again(two):
    assert two.redecode("steps") is None  # nothing heard yet
    two.use("all")
    first = two.recognize(spoken("the subtask has three subtasks", "en-us+f3", 165).to_bytes())
    assert first.hypothesis == "the subtask has three subtasks"
    cmn = two._decoder.get_cmn(False)
    again = two.redecode("steps", min_score_by_snr=((0.0, -1.0),))
    assert again.text == "the subtask has three subtasks" and again.grammar == "steps"
    assert again.threshold == -1.0 and again.timings.finalize_s > 0 and again.timings.decode_s == 0
    assert two.active_grammar == "all" and two._decoder.get_cmn(False) == cmn  # nothing else changed
    with pytest.raises(Exception, match="no speech grammar"):
        two.redecode("nothing")


def _row(sentence, in_grammar, noise, *, full=None, again=None, narrow=(), snr=20.0):
    passes = [] if again is None else [{"role": "again", "hypothesis": again[0], "rejected": None, "score": again[1]}]
    passes += [{"role": role, "hypothesis": words, "rejected": None, "score": score} for role, words, score in narrow]
    return {"sentence": sentence, "in_grammar": in_grammar, "noise": noise, "passes": passes,
            "full": {"text": full, "hypothesis": None, "snr_db": snr}}


def test_the_second_passes_thresholds_keep_rejection_and_refuse_to_add_wrong_acts():
    from teachbot.bench.asr_calibration import choose_second_pass

    def intent(text):
        return text  # every sentence its own intent

    rows = [_row("move up", True, "n", full="move up")]
    rows += [_row(f"move {k}", True, "n", again=(f"move {k}", -0.0020 - 0.0001 * k)) for k in range(5)]
    rows += [_row(f"chat {k}", False, "n", again=("move up", -0.0026 - 0.0001 * k)) for k in range(19)]
    rows += [_row("chat", False, "n")]
    chosen = choose_second_pass(rows, intent, margin=0.0, thresholds=(-0.0018, -0.0022, -0.0024, -0.0026, -0.003))
    # -0.0026 would take one of the twenty out-of-grammar clips (95 % still) and -0.003 five: -0.0026 is the most
    # that keeps 95 %; it takes all five said right
    assert chosen["again"] == ((20.0, -0.0026),)
    assert chosen["table"]["n"]["after_again"][:3] == (6, 0, 6)
    # a pass that would act on as many wrong intents as right ones is not taken
    rows = [_row("move up", True, "m", again=("move up", -0.002)), _row("move down", True, "m", again=("move up", -0.002))]
    assert choose_second_pass(rows, intent, margin=0.0, thresholds=(-0.003,))["again"] == ((20.0, 0.0),)


def test_what_a_second_pass_took_is_always_read_back():
    from teachbot.dialogue.confirmation import ConfirmationPolicy
    from teachbot.voice_side import hearing_of

    sure = Recognition(text="it has two steps", score=-0.0005, hypothesis="it has two steps")
    policy = ConfirmationPolicy()
    assert not policy.unsure(("steps",), hearing_of(sure))
    assert policy.unsure(("steps",), hearing_of(dataclasses.replace(sure, second_pass="expected")))
