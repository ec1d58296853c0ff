"""One grammar for typed and spoken input: each stage's recognizer grammar against the typed grammar, both ways.

Sentences are drawn at random from the typed Lark grammar (``speech.sampling.TypedSampler``, which reads the
Lark rules only) for every family each stage takes, and must be in that stage's recognizer grammar; sentences
drawn at random from the word graph the recognizer searches must parse, with the typed parser, to an intent the
stage takes.
"""

from __future__ import annotations

import random

import pytest

from teachbot import intents as I
from teachbot.speech.grammars import OPEN_NAME_STAGES, utterance_families

STAGES = ("greeting", "background", "introduction", "stepwise", "demonstration", "learning", "practice")


@pytest.fixture(scope="module")
def real():
    from teachbot.grammar import load_grammar
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()
    return grammar


@pytest.fixture(scope="module")
def speech(real):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
    from teachbot.speech.evaluation import default_names
    from teachbot.speech.understanding import SpeechInput

    return SpeechInput(real, PocketSphinxRecognizer(PocketSphinxConfig(accent_voices=())), names=default_names())


def _lark_accepts(grammar, text: str, start: str) -> bool:
    try:
        grammar.lark.parse(text, start=start)
    except Exception:
        return False
    return True


def _walk(graph, rng: random.Random) -> str:
    arcs: dict[int, list[tuple[int, str]]] = {}
    for s, d, w in graph.arcs:
        arcs.setdefault(s, []).append((d, w))
    state, words = graph.start, []
    while True:
        ways = arcs.get(state, [])
        if state in graph.finals and (not ways or rng.random() < 0.3):
            return " ".join(words)
        state, word = rng.choice(ways)
        words.append(word)


@pytest.mark.parametrize("stage", STAGES)
def test_what_can_be_typed_in_a_stage_can_be_said_there(real, speech, stage):
    from teachbot.speech.evaluation import default_names
    from teachbot.speech.sampling import TypedSampler

    speech.set_stage(stage)
    sampler = TypedSampler(real, default_names(), seed=STAGES.index(stage))
    drawn = sampler.for_stage(stage, 25, open_names=stage in OPEN_NAME_STAGES)
    assert {f[2:] for f in drawn} == set(real.stage_families[stage])  # every family the stage takes
    missing = [(f, s) for f, said in drawn.items() for s in said if not speech.recognizer.accepts(s)]
    assert not missing
    assert all(drawn.values())
    # the typed parser understands them (answers joined by more "and"s than it cuts at are the exception)
    unparsed = [(f, s) for f, said in drawn.items() for s in said if isinstance(real.parse(s), I.Unparsed)]
    assert all(f == "i_compound" for f, _ in unparsed), unparsed


@pytest.mark.parametrize("stage", STAGES)
def test_what_can_be_said_in_a_stage_is_typed_grammar_there(real, speech, stage):
    speech.set_stage(stage)
    graph = speech.recognizer.word_graph()
    assert graph is not None and graph.arcs
    rng = random.Random(7)
    heard = [_walk(graph, rng) for _ in range(400)]
    wrong = [(s, real.parse(s).family) for s in heard
             if isinstance(real.parse(s), I.Unparsed) or real.parse(s).family not in real.stage_families[stage]]
    # the one exception: answers joined by "and" that the Lark rule i_compound takes but the parser's own
    # splitting does not put together (two hand-action answers in one compound); typed, they fail alike
    compound = [s for s, family in wrong if family == "unparsed" and _lark_accepts(real, s, "i_compound")]
    assert [w for w in wrong if w[0] not in compound] == []
    assert len(compound) <= len(heard) // 50
    assert len(set(heard)) > 100  # the walks went all over the graph


def test_every_family_of_the_typed_grammar_is_spoken_in_some_stage(real):
    spoken = set().union(*(real.stage_families[s] for s in STAGES))
    assert {f[2:] for f in utterance_families(real)} <= spoken


@pytest.mark.parametrize("stage,said,family,check", [
    ("introduction", "it consists of three steps", "steps", lambda i: i.count == 3),
    ("introduction", "the involved hand action is close gripper", "hand_actions", lambda i: i.actions == ("close",)),
    ("stepwise", "next subtask", "cue", lambda i: True),
    ("background", "its main color should be green", "set_attribute", lambda i: i.value == "green"),
    ("learning", "the next segment should belong to grasp knife", "assign_segment",
     lambda i: i.which == "next" and i.primitive == "grasp knife"),
    ("practice", "roll more left", "feedback", lambda i: i.motion == "roll" and i.direction == "left"),
])
def test_the_issues_typed_only_sentences_are_sayable(real, speech, stage, said, family, check):
    speech.set_stage(stage)
    assert speech.recognizer.accepts(said)
    intent = real.parse(said, stage)
    assert intent.family == family and check(intent)


def test_names_slot_takes_new_names_only_where_names_are_taught(real, speech):
    speech.set_stage("introduction")
    assert speech.recognizer.accepts("the task name is grasp bottle onto tray")  # a new name, in §3.2.2's syntax
    assert speech.recognizer.accepts("the task name is grasp the bottle onto tray")
    assert not speech.recognizer.accepts("please perform the task grasp bottle onto tray")  # performed: known only
    assert speech.recognizer.accepts("please perform the task lay out table")
    speech.set_stage("learning")
    assert not speech.recognizer.accepts("the task name is grasp bottle onto tray")  # not a learning sentence
    assert not speech.recognizer.accepts("the last segment should belong to grasp bottle onto tray")
    assert speech.recognizer.accepts("the last segment should belong to place knife onto placemat")


def test_a_name_taught_in_conversation_is_sayable_at_once(real):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
    from teachbot.speech.understanding import SpeechInput

    speech = SpeechInput(real, PocketSphinxRecognizer(PocketSphinxConfig(accent_voices=())), names=["lay out table"])
    speech.set_stage("stepwise")
    assert not speech.recognizer.accepts("the next subtask is wipe zorblax")
    added = speech.learn(names=["wipe zorblax"])
    assert added == ["zorblax"]  # outside the dictionary: given a pronunciation
    assert speech.recognizer.accepts("the next subtask is wipe zorblax")
    assert real.parse("the next subtask is wipe zorblax").family == "next_subtask"


def test_threshold_choice_puts_the_rejection_target_first():
    from teachbot.bench.asr_calibration import choose

    rows = [{"threshold": float("-inf"), "intent_accuracy": 0.95, "oog_rejection": 0.5},
            {"threshold": -0.003, "intent_accuracy": 0.70, "oog_rejection": 0.99},
            {"threshold": -0.004, "intent_accuracy": 0.85, "oog_rejection": 0.91},
            {"threshold": -0.005, "intent_accuracy": 0.97, "oog_rejection": 0.80}]
    assert choose(rows)["threshold"] == -0.004  # the best intent accuracy that still rejects 90 %
    assert choose(rows, min_rejection=0.995)["threshold"] == -0.005  # none reaches it: the best balance


def test_threshold_choice_holds_the_target_for_every_voice():
    from teachbot.bench.asr_calibration import choose
    from teachbot.hardware.audio.base import Recognition
    from teachbot.speech.evaluation import Trial, sweep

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
    from teachbot.speech.evaluation import Trial, sweep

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


def _paths(graph) -> set[str]:
    arcs: dict[int, list[tuple[int, str]]] = {}
    for s, d, w in graph.arcs:
        arcs.setdefault(s, []).append((d, w))
    out, todo = set(), [(graph.start, ())]
    while todo:
        state, words = todo.pop()
        if state in graph.finals:
            out.add(" ".join(words))
        for d, w in arcs.get(state, []):
            if len(words) < 8:
                todo.append((d, words + (w,)))
    return out


def test_the_searched_word_graph_is_minimal_and_says_the_same_sentences():
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
    from teachbot.speech.jsgf import sentences

    jsgf = ("#JSGF V1.0;\ngrammar t;\npublic <u> = <a> | <b>;\n<a> = hello [big] robot | hi robot | hello robot;\n"
            "<b> = [please] (stop | stop the robot) | please stop now;\n")
    rec = PocketSphinxRecognizer(PocketSphinxConfig(accent_voices=()))
    rec.set_grammar(jsgf, "t")
    graph = rec.word_graph("t")
    assert _paths(graph) == set(sentences(jsgf)) == {
        "hello robot", "hello big robot", "hi robot", "stop", "stop the robot", "please stop", "please stop the robot",
        "please stop now"}
    # deterministic: one way on per word; minimal: "robot" ends three sentences from one shared state
    assert len({(s, w) for s, _, w in graph.arcs}) == len(graph.arcs)
    assert len({d for _, d, w in graph.arcs if w == "robot"}) == 1
    assert rec.accepts("please stop the robot") and not rec.accepts("hello big")


# ------------------------------------------------------------------------------------------------------------
# The narrow grammar of what the dialogue expects (``SpeechInput.expect``; the second pass is in
# test_speech_expect.py)

@pytest.mark.parametrize("families", [{"steps"}, {"yes", "no"}, {"hand_actions"}])
def test_the_narrow_grammar_says_what_is_expected_and_the_stage_takes(speech, families):
    speech.set_stage("introduction")
    name = speech.expect(families)
    graph = speech.recognizer.word_graph(name)
    rng = random.Random(7)
    seen = set()
    for _ in range(60):
        sentence = _walk(graph, rng)
        intent = speech.grammar.parse(sentence, "introduction")
        seen.add(intent.family)
        assert intent.family in families | {"stop", "help"}, sentence
        assert speech.recognizer.accepts(sentence, speech.main_grammar), sentence  # sayable in the stage
    assert families <= seen
    assert speech.recognizer.active_grammar == speech.main_grammar  # loading it did not switch
    speech.expect(None)


def test_nothing_expected_in_a_stage_that_takes_none_of_it(speech):
    speech.set_stage("practice")
    assert speech.expect({"steps"}) is None
    assert speech.expect(None) is None


