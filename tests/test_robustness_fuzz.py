"""Fuzzed utterances in every stage: always an answer, never an exception, no knowledge changed by garble.

The utterances are near-misses of what teachers say (the stage's own examples and the
reference's utterance families, with words swapped, doubled, dropped, conjunctions repeated,
huge numbers, unicode and control characters), so most of them come close to a family of
the grammar without being one.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teachbot import intents as I
from teachbot.app import build_manager, open_knowledge_base
from teachbot.bench.robustness import NOISE_WORDS, SEEDS, TO_STAGE, knowledge

words = st.sampled_from(SEEDS).map(str.split)


@st.composite
def near_miss(draw) -> str:
    tokens = list(draw(words))
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["swap", "double", "drop", "insert", "join"]))
        if op == "swap" and len(tokens) > 1:
            i = draw(st.integers(0, len(tokens) - 2))
            tokens[i], tokens[i + 1] = tokens[i + 1], tokens[i]
        elif op == "double" and tokens:
            i = draw(st.integers(0, len(tokens) - 1))
            tokens.insert(i, tokens[i])
        elif op == "drop" and len(tokens) > 1:
            tokens.pop(draw(st.integers(0, len(tokens) - 1)))
        elif op == "insert":
            tokens.insert(draw(st.integers(0, len(tokens))), draw(st.sampled_from(NOISE_WORDS)))
        elif op == "join":
            tokens += ["and"] * draw(st.integers(1, 3)) + draw(words)
    return " ".join(tokens)


utterance = st.one_of(near_miss(), st.text(max_size=60), st.sampled_from(SEEDS))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(stage=st.sampled_from(sorted(TO_STAGE)), said=st.lists(utterance, min_size=1, max_size=6))
def test_every_fuzzed_turn_is_answered_and_garble_changes_no_knowledge(tmp_path_factory, stage, said):
    db = tmp_path_factory.mktemp("fuzz") / "kb.sqlite"
    manager = build_manager(open_knowledge_base(db), {"confirm": "always"})
    try:
        for text in TO_STAGE[stage]:
            manager.handle_text(text)
        for text in said:
            before = knowledge(manager.kb)
            reply = manager.handle_text(text)
            assert reply.utterances or reply.displays, f"no answer to {text!r} in {manager.current}"
            assert not any("went wrong" in u for u in reply.utterances), (text, reply.utterances)
            if isinstance(reply.intent, I.Unparsed):
                assert knowledge(manager.kb) == before, f"{text!r} was not understood but changed the knowledge"
    finally:
        manager.close()


def test_a_huge_step_count_is_refused_with_the_limit_and_stores_nothing(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"), {"confirm": "always"})
    for text in TO_STAGE["introduction"] + ["the task name is lay out table", "yes"]:
        manager.handle_text(text)
    reply = manager.handle_text("it has 1000000 steps")
    assert any("at most twenty steps" in u for u in reply.utterances), reply.utterances
    manager.handle_text("yes")
    task = manager.kb.find_task("lay out table")
    assert task.root.child_count is None and task.root.children == []
    reply = manager.handle_text("it has twenty steps")
    assert any("Is this right" in u for u in reply.utterances)
    manager.handle_text("yes")
    assert len(manager.kb.find_task("lay out table").root.children) == 20
    manager.close()


def test_a_doubled_and_in_a_compound_answer_is_one_answer(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"), {"confirm": "always"})
    for text in TO_STAGE["introduction_deep"] + ["the subtask name is pick up knife", "yes"]:
        manager.handle_text(text)
    reply = manager.handle_text("it is a primitive subtask and and the hand action is close gripper")
    assert any("close gripper" in u and "Is this right" in u for u in reply.utterances), reply.utterances
    manager.handle_text("yes")
    knife = manager.kb.find_task("lay out table").root.children[0]
    assert knife.child_count == 0 and knife.hand_actions == ["close"]
    manager.close()
