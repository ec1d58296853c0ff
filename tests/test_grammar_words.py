"""Words real teachers use: the vocabulary, British spellings, names that are refused with a reason
and a suggestion, and "did you mean …?" for a misspelt word (issue 18, item 4)."""

import pytest

from teachbot import intents as I
from teachbot.app import build_manager, open_knowledge_base
from teachbot.grammar import Vocabulary, load_grammar
from teachbot.grammar.parser import edit_distance
from teachbot.stages.introduction import PROPOSED_HAND_ACTIONS


@pytest.fixture(scope="module")
def grammar():
    return load_grammar(Vocabulary.load())


def test_the_vocabulary_holds_the_verbs_and_objects_of_a_kitchen_and_a_workbench():
    vocab = Vocabulary.load()
    assert len(vocab.phrases("action")) >= 150
    for verb in ("make", "prepare", "set up", "pick", "get", "fetch", "drop", "hand over", "tidy up", "organise"):
        assert verb in vocab.phrases("action")
    for thing in ("saucer", "kettle", "screwdriver", "spanner", "wrench", "chopping board"):
        assert thing in vocab.phrases("object")


@pytest.mark.parametrize("name, slots", [
    ("make table", {"action": "make", "object": "table"}),  # the reference's Subject 2 (Fig 6-16)
    ("pick fork", {"action": "pick", "object": "fork"}),
    ("hand over the cup to the bottle", {"action": "hand over", "object": "cup", "target": "bottle"}),
    ("pick up fork", {"action": "pick up", "object": "fork"}),  # the longer verb still wins
])
def test_names_real_teachers_gave_follow_the_syntax(grammar, name, slots):
    parsed = grammar.parse_name(name).as_dict()
    assert {k: parsed[k] for k in slots} == slots


def test_pick_proposes_closing_the_hand():
    assert PROPOSED_HAND_ACTIONS["pick"] == ("close",)


def test_british_colour_is_asked_as_american_color(grammar):
    intent = grammar.parse("what colour is it", "background")
    assert isinstance(intent, I.AskAttribute) and intent.attribute == "color" and intent.subject.kind == "it"


@pytest.mark.parametrize("name, word, problem, suggestion", [
    ("fork pick", "fork", "no_action", "pick fork"),
    ("knife onto placemat place", "knife", "no_action", "place knife onto placemat"),
    ("grasps knife", "grasps", "no_action", "grasp knife"),
    ("pik up fork", "pik", "no_action", "pick up fork"),
])
def test_a_refused_name_says_which_word_and_offers_the_nearest_name(grammar, name, word, problem, suggestion):
    advice = grammar.name_advice(name)
    assert (advice.word, advice.problem, advice.suggestion) == (word, problem, suggestion)
    assert grammar.parse_name(advice.suggestion) is not None


def test_edit_distance_counts_a_swap_once_and_stops_past_its_limit():
    assert edit_distance("subtsk", "subtask") == 1
    assert edit_distance("stpes", "steps") == 1  # neighbours swapped
    assert edit_distance("kitten", "sitting", 5) == 3
    assert edit_distance("abc", "xyzuvw", 2) == 3  # more than the limit


def test_did_you_mean_and_a_yes_takes_it(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        for line in ("hi robot", "I would like to teach you a task", "it is ready", "no",
                     "the task name is make table and it has two steps", "yes"):
            manager.handle_text(line)
        said = manager.handle_text("the subtsk name is pick fork and it is a primitive subtask "
                                   "and the hand action is close gripper").utterances
        assert said == ["I do not know the word subtsk. Did you mean subtask?"]
        said = " ".join(manager.handle_text("yes").utterances)
        assert "subtask name is pick fork" in said  # taken as if said right
        refused = " ".join(manager.handle_text("the subtask name is fork place onto placemat and it is a "
                                               "primitive subtask and the hand action is open gripper").utterances)
        assert "fork is not an action I know" in refused and "Did you mean 'place fork onto placemat'?" in refused
        # a word with no single near neighbour gets no guess
        assert "Did you mean" not in " ".join(manager.handle_text("the qqqqqq name is x").utterances)
    finally:
        manager.close()


@pytest.mark.parametrize("undo", ["undo", "take that back", "go back"])  # in practice "go back" moves back
def test_undo_takes_the_last_read_back_answer_back(tmp_path, undo):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        for line in ("hi robot", "I would like to teach you a task", "it is ready", "no",
                     "the task name is make table and it has three steps", "yes",
                     "the subtask name is pick fork and it is a primitive subtask and the hand action is close gripper",
                     "yes"):
            manager.handle_text(line)
        read_back = " ".join(manager.handle_text("the subtask name is pick knife and it is a primitive subtask "
                                                 "and the hand action is close gripper").utterances)
        assert "is this right" not in read_back.lower() and "third step" in read_back  # read back, then on
        root = manager.kb.task(manager.ctx.task_id).root
        assert [c.name for c in root.children][:2] == ["pick fork", "pick knife"]
        again = " ".join(manager.handle_text(undo).utterances)
        assert "taken back" in again and "name of this subtask" in again  # asked for that subtask again
        assert manager.kb.task(manager.ctx.task_id).root.children[1].name is None
    finally:
        manager.close()


def test_go_back_stays_the_correction_that_moves_back_in_practice(grammar):
    intent = grammar.parse("go back", "practice")
    assert isinstance(intent, I.Feedback) and (intent.motion, intent.direction) == ("move", "backward")


@pytest.mark.parametrize("name, said, meant", [
    ("pick up fork", "spoon", "pick up spoon"),  # an object replaces the object
    ("place knife onto placemat", "fork", "place fork onto placemat"),
    ("pick up fork", "grasp", "grasp fork"),  # an action replaces the whole action
    ("move knife down to placemat", "up", "move knife up to placemat"),  # a preposition its word
    ("pick up fork", "place spoon onto plate", "place spoon onto plate"),  # a whole name replaces it
    ("pick up spoom", "spoon", "pick up spoon"),  # a word outside the vocabulary is the one meant
    ("place knife onto placemat", "knife", "place knife onto placemat"),  # already so
    ("pick up fork", "blue", None),  # a colour has no place in a name
])
def test_i_meant_replaces_the_word_of_its_kind(grammar, name, said, meant):
    assert grammar.meant_name(name, said) == meant


@pytest.mark.parametrize("text, said", [("I meant spoon", "spoon"), ("sorry, I meant pick up spoon", "pick up spoon"),
                                        ("no, I meant to say fork", "fork")])
def test_i_meant_is_understood_in_the_introduction(grammar, text, said):
    intent = grammar.parse(text, "introduction")
    assert isinstance(intent, I.Meant) and intent.said == said


def _introduce(manager, *lines):
    for line in ("hi robot", "I would like to teach you a task", "it is ready", "no", *lines):
        manager.handle_text(line)


def test_i_meant_corrects_a_name_read_back_for_confirmation(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        _introduce(manager, "the task name is lay out knife")
        said = " ".join(manager.handle_text("I meant fork").utterances)
        assert said == "The task name is lay out fork. Is this right?"
        manager.handle_text("yes")
        assert manager.kb.task(manager.ctx.task_id).root.name == "lay out fork"
    finally:
        manager.close()


def test_i_meant_corrects_a_name_the_adaptive_policy_already_kept(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        _introduce(manager, "the task name is make table and it has three steps", "yes",
                   "the subtask name is pick fork and it is a primitive subtask and the hand action is close gripper",
                   "yes", "the subtask name is pick knife and it is a primitive subtask "
                   "and the hand action is close gripper")
        root = manager.kb.task(manager.ctx.task_id).root
        assert [c.name for c in root.children][:2] == ["pick fork", "pick knife"]  # kept without a question
        said = " ".join(manager.handle_text("I meant spoon").utterances)
        root = manager.kb.task(manager.ctx.task_id).root
        assert root.children[1].name == "pick spoon" and root.children[1].hand_actions == ["close"]
        assert root.children[0].name == "pick fork"  # the answer before stays
        assert "pick spoon" in said and "third step" in said  # read back, and on to the next step
    finally:
        manager.close()


def test_i_meant_with_nothing_to_change_or_a_word_that_does_not_fit(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        _introduce(manager)
        assert "no name just now" in " ".join(manager.handle_text("I meant spoon").utterances)
        manager.handle_text("the task name is lay out knife")
        said = " ".join(manager.handle_text("I meant blue").utterances)
        assert "could not fit blue into lay out knife" in said
        assert manager.kb.task(manager.ctx.task_id).root.name is None  # nothing kept by it
    finally:
        manager.close()


def test_hi_robot_in_the_middle_of_a_teaching_is_answered_and_the_teaching_goes_on(tmp_path):
    manager = build_manager(open_knowledge_base(tmp_path / "kb.sqlite"))
    try:
        _introduce(manager, "the task name is lay out knife", "yes")
        said = " ".join(manager.handle_text("hi robot").utterances)
        assert "still in the introduce overall task stage" in said
        assert manager.current == "introduction"
        assert " ".join(manager.handle_text("it has two steps").utterances) == \
            "The task has two steps. Is this right?"
    finally:
        manager.close()
