"""The strict speech grammar (``phrases.CANONICAL``): every sentence parses to its family, stages stay small."""

from __future__ import annotations

import pytest

from teachbot.hardware.audio.jsgf import sentences
from teachbot.hardware.audio.phrases import CANONICAL, build_jsgf


@pytest.fixture(scope="module")
def real():
    from teachbot.grammar import load_grammar

    return load_grammar()


NAMES = ("lay out table", "pick up knife", "place knife onto placemat")


@pytest.mark.parametrize("family", sorted(CANONICAL))
def test_every_spoken_sentence_parses_to_its_family(real, family):
    g = build_jsgf([family], real.vocabulary, names=NAMES, open_names=False, always=())
    said = sentences(g, 3000)
    assert said, family
    for s in said[:: max(1, len(said) // 60)]:
        intent = real.parse(s)
        assert intent is not None and intent.family == family[2:], (family, s, intent)


def test_names_slot_open_only_where_names_are_taught(real):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer

    rec = PocketSphinxRecognizer()
    for name, open_names in (("closed", False), ("open", True)):
        g = build_jsgf(["i_name_is", "i_ask_about"], real.vocabulary, names=NAMES, open_names=open_names)
        rec.set_grammar(g.text, name)
    for grammar in ("closed", "open"):
        assert rec.accepts("the task name is lay out table", grammar)
        assert rec.accepts("what do you know about pick up knife", grammar)
        assert rec.accepts("stop the robot", grammar)  # i_stop joins every grammar
        assert not rec.accepts("what do you know about grasp bottle", grammar)  # asked about: known names only
    assert not rec.accepts("the task name is grasp bottle onto tray", "closed")
    assert rec.accepts("the task name is grasp bottle onto tray", "open")
    assert not rec.accepts("the task name is grasp the bottle onto tray", "open")  # no modifiers in speech
    assert real.parse("the task name is grasp bottle onto tray").family == "name_is"


def test_no_look_alike_optional_words(real):
    g = build_jsgf(["i_steps", "i_cue", "i_follow"], real.vocabulary, always=())
    said = set(sentences(g, 5000))
    assert "the task has three steps" in said and "the task has three step" not in said
    assert "it has one step" in said and "it has one steps" not in said
    assert "task has three steps" not in said  # "the" is not optional
    assert "first step" in said and "first steps" not in said
    assert "tele operation follow me" not in said
    assert all(len(s.split()) >= 2 for s in said if s != "then")  # two words or more (§7.1.4)


def test_stage_grammars_are_small_and_hold_the_corpus(real):
    from teachbot.hardware.audio.evaluation import CORPUS, default_names
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer
    from teachbot.hardware.audio.speech import SpeechGrammars, SpeechInput

    grammars = SpeechGrammars(real, tuple(default_names()))
    generated = SpeechGrammars(real, tuple(default_names()), canonical=False)
    speech = SpeechInput(real, PocketSphinxRecognizer(), names=default_names())
    for stage, said in CORPUS.items():
        assert len(grammars.for_stage(stage).text) < len(generated.for_stage(stage).text) / 2, stage
        speech.set_stage(stage)
        for text in said:
            assert speech.recognizer.accepts(text), (stage, text)
    speech.set_stage("practice")
    assert not speech.recognizer.accepts("right")  # single look-alike words are typed, not spoken
    assert not speech.recognizer.accepts("halt")
    assert speech.recognizer.accepts("stop")


def test_threshold_choice_puts_the_rejection_target_first():
    from teachbot.hardware.audio.calibrate import choose

    rows = [{"threshold": float("-inf"), "intent_accuracy": 0.95, "oog_rejection": 0.5},
            {"threshold": -0.003, "intent_accuracy": 0.70, "oog_rejection": 0.99},
            {"threshold": -0.004, "intent_accuracy": 0.85, "oog_rejection": 0.91},
            {"threshold": -0.005, "intent_accuracy": 0.97, "oog_rejection": 0.80}]
    assert choose(rows)["threshold"] == -0.004  # the best intent accuracy that still rejects 90 %
    assert choose(rows, min_rejection=0.995)["threshold"] == -0.005  # none reaches it: the best balance


def test_threshold_choice_holds_the_target_for_every_voice():
    from teachbot.hardware.audio.base import Recognition
    from teachbot.hardware.audio.calibrate import choose
    from teachbot.hardware.audio.evaluation import Trial, sweep

    def trial(said, heard, score, voice, in_grammar=True):
        rec = Recognition(text=heard, score=score, hypothesis=heard)
        return Trial(said, "g", in_grammar, f"{voice}/floor", rec, 1.0, 1.0, 0.3)

    # voice a: its out-of-grammar clips score low; voice b: one scores as high as a correct sentence
    trials = [trial("hello robot", "hello robot", -0.0020, "a"), trial("stop", "stop", -0.0034, "b"),
              *[trial(f"noise {k}", "stop", -0.0045, "a", False) for k in range(5)],
              *[trial(f"noise {k}", "stop", -0.0050, "b", False) for k in range(4)],
              trial("noise 9", "stop", -0.0032, "b", False)]
    rows = sweep(trials, lambda text: text or "none", [-0.0030, -0.0035])
    by = {r["threshold"]: r for r in rows}
    assert by[-0.0035]["oog_rejection"] == 0.9 and by[-0.0035]["worst_voice_rejection"] == 0.8
    assert by[-0.0030]["worst_voice_rejection"] == 1.0
    assert by[-0.0035]["intent_accuracy"] == 1.0 and by[-0.0030]["intent_accuracy"] == 0.5
    # 90 % over both voices at -0.0035, but voice b only rejects 80 % there: the stricter threshold wins
    assert choose(rows)["threshold"] == -0.0030


def test_sweep_applies_the_stricter_threshold_to_contested_hypotheses_only():
    from teachbot.hardware.audio.base import Recognition
    from teachbot.hardware.audio.evaluation import Trial, sweep

    def trial(said, heard, score, contested, in_grammar=True):
        rec = Recognition(text=heard, score=score, hypothesis=heard, contested=contested)
        return Trial(said, "g", in_grammar, "c", rec, 1.0, None, None)

    trials = [trial("hello robot", "hello robot", -0.0040, False),  # low but uncontested: kept at (-0.0042, x)
              trial("stop the robot", "stop the robot", -0.0030, True),  # contested but high: kept
              trial("hi robot", "hi robot", -0.0039, True),  # contested and low: rejected at (-0.0042, -0.0036)
              trial("call my mother", "hello robot", -0.0041, True, in_grammar=False)]
    rows = sweep(trials, lambda text: text or "none", [-0.0042], [-0.0042, -0.0036])
    assert [(r["threshold"], r["contested_threshold"]) for r in rows] == [
        (float("-inf"), float("-inf")), (-0.0042, -0.0042), (-0.0042, -0.0036)]
    assert [round(r["intent_accuracy"], 3) for r in rows] == [1.0, 1.0, 0.667]
    assert [r["oog_rejection"] for r in rows] == [0.0, 0.0, 1.0]
    plain = sweep(trials, lambda text: text or "none", [-0.0035])  # one threshold: contested or not alike
    assert [round(r["intent_accuracy"], 3) for r in plain] == [1.0, 0.333] and plain[1]["contested_threshold"] == -0.0035


def test_garbage_loop_is_a_grammar_alternative_that_never_passes_as_text():
    from teachbot.hardware.audio.pocketsphinx_engine import GARBAGE_PREFIX, PocketSphinxConfig, \
        PocketSphinxRecognizer

    rec = PocketSphinxRecognizer(PocketSphinxConfig(garbage_weight=1e-20, min_score=None))
    rec.set_grammar("#JSGF V1.0;\ngrammar t;\npublic <u> = hello robot | stop;\n", "g")
    assert rec.accepts("hello robot") and not rec.accepts("hello")
    assert rec.accepts(f"{GARBAGE_PREFIX}aa {GARBAGE_PREFIX}b")  # the loop is in the search graph
    assert rec.added_words[f"{GARBAGE_PREFIX}aa"] == ("AA", "garbage")


def test_next_subtask_and_segments_take_task_names_not_bare_objects(real):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer

    rec = PocketSphinxRecognizer()
    g = build_jsgf(["i_next_subtask", "i_assign_segment"], real.vocabulary, names=NAMES, open_names=False)
    rec.set_grammar(g.text, "g")
    assert rec.accepts("the next subtask is pick up knife")
    assert rec.accepts("the last segment should belong to place knife onto placemat")
    assert not rec.accepts("the next subtask is bottle")  # "grasp knife" was heard as "drink"
    assert not rec.accepts("the next segment belongs to knife")
    assert real.parse("the next subtask is pick up knife").family == "next_subtask"
    bare = build_jsgf(["i_next_subtask"], real.vocabulary, names=(), open_names=False, always=())
    assert sentences(bare, 50)  # no names known yet: the slot falls back to what can be said
