"""JSGF generation from a Lark grammar: a small grammar in teachbot's conventions, then the real one."""

from __future__ import annotations

import lark
import pytest

from teachbot.speech.jsgf import JsgfError, JsgfOptions, factor, lark_to_jsgf, regex_language, sentences

SMALL = r'''
start: i_greeting | i_stop | i_steps | i_role | i_follow | i_name | i_cue | i_list
i_greeting: GREET ROBOT | "good" DAYTIME [ROBOT]
i_stop: "stop" | "stop" "the" ROBOT | "emergency" "stop"
i_follow: "teleoperation" ["system"] "follow" "me"
i_steps: ["the"] KIND ("has" | "includes") NUMBER STEP_WORD
i_role: "the" "functional" "role" "is" ROLES
i_name: "the" KIND "name" "is" name
i_cue: ordinal STEP_WORD "."?
i_list: "list" object_w ("and" object_w)*
name: ACTION ["the"] OBJECT [DIR_PREP ["the"] OBJECT]
ordinal: "first" | "next"
object_w: "knife" | "fork" | "placemat"
GREET: "hi" | "hello"
ROBOT: "robot"
DAYTIME: "morning"i | "afternoon"
KIND: "task" | "subtask"
STEP_WORD: "step" | "steps"
NUMBER: "one" | "two" | "three" | /[0-9]+/
ACTION: "grasp" | "place" | "pick up"
OBJECT: "knife" | "fork" | "placemat"
DIR_PREP: "onto" | "to"
ROLES: /[a-z]+( [a-z]+)*/
%import common.WS
%ignore WS
'''

ALL = ["i_greeting", "i_steps", "i_role", "i_follow", "i_name", "i_cue", "i_list"]


@pytest.fixture(scope="module")
def small() -> lark.Lark:
    return lark.Lark(SMALL, start="start", maybe_placeholders=True)


def roles() -> JsgfOptions:
    return JsgfOptions(dictation={"ROLES": ["cutting food", "eating"]})


def test_sentences_cover_each_family_and_stop_is_always_there(small):
    g = lark_to_jsgf(small, ["i_greeting"], options=roles())
    said = set(sentences(g))
    assert {"hello robot", "hi robot", "good morning robot", "good afternoon"} <= said
    assert {"stop", "stop the robot", "emergency stop"} <= said  # i_stop joined without being asked
    assert "the task has three steps" not in said
    assert g.families == ("i_greeting", "i_stop")


def test_optional_the_is_kept_in_one_form_only(small):
    required = set(sentences(lark_to_jsgf(small, ALL, options=JsgfOptions(
        fillers={"the": "require"}, dictation={"ROLES": ["eating"]})), 5000))
    assert "the task has two steps" in required and "task has two steps" not in required
    assert "grasp the knife" not in required  # not a family on its own
    assert "the task name is grasp the knife onto the placemat" in required
    assert "the task name is grasp knife onto placemat" not in required
    dropped = set(sentences(lark_to_jsgf(small, ALL, options=JsgfOptions(
        fillers={"the": "drop"}, dictation={"ROLES": ["eating"]})), 5000))
    assert "task has two steps" in dropped and "the task has two steps" not in dropped
    assert "the task name is grasp knife onto placemat" in dropped  # "the" before "task" is not optional
    kept = set(sentences(lark_to_jsgf(small, ALL, options=JsgfOptions(
        filler_policy="keep", fillers={"the": "drop"}, dictation={"ROLES": ["eating"]})), 5000))
    assert {"task has two steps", "the task has two steps"} <= kept
    default = set(sentences(lark_to_jsgf(small, ALL, options=roles()), 5000))  # no fillers by default
    assert {"task has two steps", "the task has two steps"} <= default
    # a word that is optional but not a filler stays optional
    assert {"teleoperation follow me", "teleoperation system follow me"} <= required


def test_merged_words_and_unspeakable_alternatives(small):
    g = lark_to_jsgf(small, ["i_steps", "i_cue"], options=JsgfOptions(merge_words={"steps": "step"},
                                                                      dictation={"ROLES": ["x"]}))
    said = set(sentences(g, 5000))
    assert "the task has two step" in said and "the task has two steps" not in said
    assert not any(ch.isdigit() for s in said for ch in s)  # /[0-9]+/ cannot be spoken
    assert "first step" in said and "next step" in said  # the optional "." became nothing
    assert "steps" not in g.words and "step" in g.words


def test_free_text_terminal_needs_a_word_list(small):
    with pytest.raises(JsgfError, match="ROLES"):
        lark_to_jsgf(small, ["i_role"])
    g = lark_to_jsgf(small, ["i_role"], options=roles())
    assert set(sentences(g)) >= {"the functional role is cutting food", "the functional role is eating"}


def test_unknown_family_is_a_clear_error(small):
    with pytest.raises(JsgfError, match="i_nonsense"):
        lark_to_jsgf(small, ["i_nonsense"], options=roles())


def test_repetition_is_limited_and_not_left_recursive(small):
    g = lark_to_jsgf(small, ["i_list"], options=roles())
    said = set(sentences(g, 5000))
    assert "list knife" in said and "list knife and fork and placemat" in said
    assert "list knife and fork and placemat and knife" not in said  # max_repeats=1: the loop runs twice
    once = set(sentences(lark_to_jsgf(small, ["i_list"], options=JsgfOptions(
        max_repeats=0, dictation={"ROLES": ["x"]})), 5000))
    assert "list knife and fork" in once and "list knife and fork and placemat" not in once
    unlimited = lark_to_jsgf(small, ["i_list"], options=JsgfOptions(max_repeats=None, dictation={"ROLES": ["x"]}))
    assert ")*" in unlimited.text
    for line in g.text.splitlines():  # PocketSphinx refuses left recursion: no rule starts with itself
        if line.startswith("<") and " = " in line:
            head, body = line.split(" = ", 1)
            assert not body.startswith(head)


def test_regex_language():
    assert sorted(regex_language("(?:hello|hi)")) == ["hello", "hi"]
    assert sorted(regex_language("(?:afternoon|(?i:morning))")) == ["afternoon", "morning"]
    assert sorted(regex_language("colou?r")) == ["color", "colour"]


def test_factor_shares_beginnings_and_endings():
    text = factor([["go", "to", "<x>"], ["go", "back", "to", "<x>"], ["stop"]])
    assert text.count("<x>") == 1
    assert set(sentences(f"#JSGF V1.0;\ngrammar t;\npublic <u> = {text};\n<x> = a | b;\n")) == {
        "go to a", "go to b", "go back to a", "go back to b", "stop"}


def test_pocketsphinx_accepts_the_generated_grammar(small):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer

    g = lark_to_jsgf(small, ALL, options=roles())
    rec = PocketSphinxRecognizer()
    rec.set_grammar(g.text)
    for s in sentences(g, 300):
        assert rec.accepts(s), s
    assert not rec.accepts("the task has")
    assert not rec.accepts("hello morning")


# -- the project's grammar ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def real():
    from teachbot.grammar import load_grammar
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()
    return grammar


def test_real_grammar_stage_grammars_hold_the_teachers_sentences(real):
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer
    from teachbot.speech.grammars import utterance_families
    from teachbot.speech.understanding import SpeechInput

    families = utterance_families(real)
    assert "i_stop" in families and "i_greeting" in families and len(families) > 20
    speech = SpeechInput(real, PocketSphinxRecognizer(), names=("lay out table", "pour liquid"))
    expected = {
        "greeting": ["hello robot", "good morning robot", "i would like to teach you a task", "yes it is"],
        "introduction": ["the task has three steps", "the first subtask is pick up knife",
                         "the task name is lay out table"],
        "demonstration": ["teleoperation system follow me", "first step", "next step", "start to pour to right"],
        "practice": ["move more left", "turn more down", "move faster"],
    }
    for stage, said in expected.items():
        speech.set_stage(stage)
        for text in said + ["stop", "stop the robot"]:
            assert speech.recognizer.accepts(text), (stage, text)
    speech.set_stage("practice")
    assert not speech.recognizer.accepts("the task has three steps")  # not a practice utterance
    assert not speech.recognizer.accepts("tele operation system follow me")  # sounds like teleoperation
    speech.set_stage("greeting")
    assert not speech.recognizer.accepts("please perform the task clean the kitchen for me")
    speech.learn(names=["clean the kitchen"])
    assert "kitchen" not in speech.recognizer.added_words  # in the dictionary already; the grammar is rebuilt
    assert speech.recognizer.accepts("please perform the task clean the kitchen for me")


def test_real_grammar_sentences_parse_to_their_family(real):
    from teachbot.speech.grammars import SpeechGrammars

    grammars = SpeechGrammars(real, names=("lay out table",))
    for family in ("i_greeting", "i_cue", "i_feedback", "i_steps", "i_go_stage", "i_yes"):
        g = grammars.for_families([family])
        samples = sentences(g, 400)
        assert samples, family
        for s in samples[:: max(1, len(samples) // 25)]:
            intent = real.parse(s)
            assert intent.family in (family[2:], "stop"), (family, s, intent)
