"""The utterance grammar: every family the reference's teachers used, near misses, names, fuzzing."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teachbot import intents as I
from teachbot.grammar import Grammar, Vocabulary, normalize


@pytest.fixture(scope="module")
def grammar():
    return Grammar()


POSITIVE = [
    # everywhere
    ("hi robot", I.Greeting, {}), ("Hello robot!", I.Greeting, {}), ("good morning", I.Greeting, {}),
    ("robot good afternoon", I.Greeting, {}),
    ("I'd like to teach you a task", I.TeachTask, {}), ("I would like to teach you a task", I.TeachTask, {}),
    ("I am going to teach you a task", I.TeachTask, {}), ("I am to teach you a task", I.TeachTask, {}),
    ("teach you a task", I.TeachTask, {}),
    ("please perform the task lay out table for me", I.PerformTask, {"name": "lay out table"}),
    ("please execute the task pour juice for me", I.PerformTask, {"name": "pour juice"}),
    ("yes", I.Yes, {}), ("yes it is", I.Yes, {}), ("yes please", I.Yes, {}), ("Yes, I do.", I.Yes, {}),
    ("yes I am", I.Yes, {}), ("yes you are right", I.Yes, {}), ("Yes, you are.", I.Yes, {}),
    ("no", I.No, {"redo": False}), ("no it is not", I.No, {}), ("no it isn't right", I.No, {}),
    ("no I don't", I.No, {}), ("no I am not", I.No, {}), ("no you are wrong", I.No, {}),
    ("no you are not right", I.No, {}), ("no, that is wrong", I.No, {"redo": True}),
    ("it is ready", I.Ready, {}), ("It's ready.", I.Ready, {}),
    ("teleoperation system follow me", I.FollowMe, {}), ("teleoperation follow me", I.FollowMe, {}),
    ("teleoperation system stop following me", I.StopFollowing, {}),
    ("teleoperation stop following me", I.StopFollowing, {}),
    ("start to pour to left", I.StartPour, {"direction": "left"}),
    ("start to pour to right", I.StartPour, {"direction": "right"}), ("stop pouring", I.StopPour, {}),
    ("go to the next teaching and learning stage", I.GoToStage, {"target": "next"}),
    ("go to the last teaching and learning stage", I.GoToStage, {"target": "previous"}),
    ("go to the previous teaching and learning stage", I.GoToStage, {"target": "previous"}),
    ("go to next teaching stage", I.GoToStage, {"target": "next"}),
    ("go to the check background knowledge stage", I.GoToStage, {"target": "background"}),
    ("go to the introduce overall task stage", I.GoToStage, {"target": "introduction"}),
    ("go to the teach task step by step stage", I.GoToStage, {"target": "stepwise"}),
    ("go to the demonstrate task in whole stage", I.GoToStage, {"target": "demonstration"}),
    ("go to the practice task stage", I.GoToStage, {"target": "practice"}),
    ("what can I say", I.Help, {}), ("show me the task structure", I.ShowStructure, {}),
    ("stop", I.Stop, {}), ("stop the robot", I.Stop, {}), ("emergency stop", I.Stop, {}),
    # stage 1
    ("switch to objects", I.SwitchFocus, {"focus": "objects"}), ("switch to tasks", I.SwitchFocus, {"focus": "tasks"}),
    ("what objects do you know about", I.ListObjects, {}), ("tell me what objects you know about", I.ListObjects, {}),
    ("what tasks do you know about", I.ListTasks, {}), ("tell me what tasks you know about", I.ListTasks, {}),
    ("what do you know about fork", I.AskAbout, {"subject": I.Subject(name="fork")}),
    ("do you know anything about the knife", I.AskAbout, {"subject": I.Subject(name="knife")}),
    ("tell me your knowledge about pour juice", I.AskAbout, {"subject": I.Subject(name="pour juice")}),
    ("tell me anything about knife", I.AskAbout, {"subject": I.Subject(name="knife")}),
    ("tell me your knowledge about the subtask", I.AskAbout, {"subject": I.Subject(kind="subtask")}),
    ("tell me its color", I.AskAttribute, {"attribute": "color", "subject": I.Subject(kind="it")}),
    ("tell me the main color", I.AskAttribute, {"attribute": "color"}),
    ("do you know the object's name", I.AskAttribute, {"attribute": "name", "subject": I.Subject(kind="object")}),
    ("tell me the name of this object", I.AskAttribute, {"attribute": "name", "subject": I.Subject(kind="this")}),
    ("what is this object", I.AskAttribute, {"attribute": "name", "subject": I.Subject(kind="this")}),
    ("do you know this object", I.AskAttribute, {"attribute": "name", "subject": I.Subject(kind="this")}),
    ("tell me its name", I.AskAttribute, {"attribute": "name", "subject": I.Subject(kind="it")}),
    ("continue", I.Yes, {}), ("go on", I.Yes, {}),
    ("tell me its functional role", I.AskAttribute, {"attribute": "roles"}),
    ("tell me the docking pose", I.AskAttribute, {"attribute": "docking_pose"}),
    ("do you know the grasping pose", I.AskAttribute, {"attribute": "grasping_pose"}),
    ("tell me the typical staying places of knife", I.AskAttribute,
     {"attribute": "places", "subject": I.Subject(name="knife")}),
    ("do you know where you would normally find the object", I.AskAttribute, {"attribute": "places"}),
    ("tell me its typical staying places", I.AskAttribute, {"attribute": "places"}),
    ("how many subtasks does it have", I.AskAttribute, {"attribute": "steps", "subject": I.Subject(kind="it")}),
    ("tell me the number of subtasks the task has", I.AskAttribute, {"attribute": "steps"}),
    ("tell me how many steps pour juice has", I.AskAttribute,
     {"attribute": "steps", "subject": I.Subject(name="pour juice")}),
    ("tell me the number of steps of set the table", I.AskAttribute,
     {"attribute": "steps", "subject": I.Subject(name="set the table")}),
    ("tell me its involved actions", I.AskAttribute, {"attribute": "actions"}),
    ("tell me the involved objects of pour juice", I.AskAttribute,
     {"attribute": "objects", "subject": I.Subject(name="pour juice")}),
    ("tell me the task's involved actions", I.AskAttribute, {"attribute": "actions"}),
    ("the main color is red", I.SetAttribute, {"attribute": "color", "value": "red"}),
    ("its color should be blue", I.SetAttribute, {"attribute": "color", "value": "blue"}),
    ("its functional roles are cut food and spread butter", I.SetAttribute,
     {"attribute": "roles", "value": "cut food and spread butter"}),
    ("the typical staying places should be table", I.SetAttribute, {"attribute": "places", "value": "table"}),
    ("its typical staying places is table", I.SetAttribute, {"attribute": "places", "value": "table"}),
    ("its name is spatula", I.NameIs, {"name": "spatula"}),
    ("the object name should be spatula", I.NameIs, {"name": "spatula", "kind": "object"}),
    # task introduction
    ("the task name is lay out table", I.NameIs, {"name": "lay out table", "kind": "task"}),
    ("the subtask name is pick up knife", I.NameIs, {"name": "pick up knife", "kind": "subtask"}),
    ("it is lay out fork", I.NameIs, {"name": "lay out fork"}),
    ("the first subtask is pick up knife", I.NameIs, {"name": "pick up knife", "ordinal": 1}),
    ("the second subtask is place knife onto placemat", I.NameIs, {"ordinal": 2}),
    ("it has two steps", I.StepsAre, {"count": 2}), ("It includes TWO subtasks.", I.StepsAre, {"count": 2}),
    ("the task consists of 3 child subtasks", I.StepsAre, {"count": 3}),
    ("it has zero subtasks", I.StepsAre, {"count": 0}), ("the subtask has zero steps", I.StepsAre, {"count": 0}),
    ("it is a primitive subtask", I.StepsAre, {"count": 0}),
    ("the subtask is a primitive subtask", I.StepsAre, {"count": 0}),
    ("there is no hand action", I.HandActionsAre, {"actions": ()}),
    ("it has no hand action involved", I.HandActionsAre, {"actions": ()}),
    ("the step has no hand action involved", I.HandActionsAre, {"actions": ()}),
    ("there is no hand action involved in the subtask", I.HandActionsAre, {"actions": ()}),
    ("the hand action is close gripper", I.HandActionsAre, {"actions": ("close",)}),
    ("the involved robot hand action is open hand", I.HandActionsAre, {"actions": ("open",)}),
    ("the involved hand actions include close hand and open hand", I.HandActionsAre,
     {"actions": ("close", "open")}),
    ("the involved robot hand actions are open hand and close hand", I.HandActionsAre,
     {"actions": ("open", "close")}),
    ("the involved objects are knife and fork", I.InvolvedObjectsAre, {"objects": ("knife", "fork")}),
    ("the involved object is bottle", I.InvolvedObjectsAre, {"objects": ("bottle",)}),
    ("go to its parent subtask", I.TreeNavigate, {"where": "parent"}),
    ("go to its next subtask", I.TreeNavigate, {"where": "next"}),
    ("go to its last subtask", I.TreeNavigate, {"where": "previous"}),
    ("go to its previous subtask", I.TreeNavigate, {"where": "previous"}),
    ("go to its child subtask", I.TreeNavigate, {"where": "child"}),
    ("wipe is an action", I.TeachWord, {"word": "wipe", "category": "action"}),
    ("it is an object", I.TeachWord, {"word": None, "category": "object"}),
    ("it is a target", I.TeachWord, {"category": "object"}),
    ("it is a direction", I.TeachWord, {"category": "dir_prep"}),
    # stages 3 to 6
    ("the next subtask is pick up knife", I.NextSubtaskIs, {"name": "pick up knife"}),
    ("first step", I.SegmentationCue, {}), ("first subtask", I.SegmentationCue, {}),
    ("next step", I.SegmentationCue, {}), ("next subtask", I.SegmentationCue, {}), ("then", I.SegmentationCue, {}),
    ("stop here", I.PauseHere, {}), ("pause here", I.PauseHere, {}),
    ("segmentation move forward", I.SegmentationMove, {"direction": "forward"}),
    ("segmentation move backward", I.SegmentationMove, {"direction": "backward"}),
    ("the last segment should belong to grasp knife", I.AssignSegment, {"which": "last", "primitive": "grasp knife"}),
    ("the next path segment belongs to move up knife", I.AssignSegment, {"which": "next"}),
    ("the last episode is assigned to approach knife", I.AssignSegment, {"which": "last"}),
    ("the next segment should be assigned to approach fork", I.AssignSegment, {"primitive": "approach fork"}),
    ("the path segment just shown to me belongs to pick up knife", I.AssignSegment, {"which": "shown"}),
    ("the segment just shown should belong to grasp fork", I.AssignSegment, {"which": "shown"}),
    ("move more forward", I.Feedback, {"motion": "move", "direction": "forward"}),
    ("move backward", I.Feedback, {"direction": "backward"}), ("move more left", I.Feedback, {"direction": "left"}),
    ("move right", I.Feedback, {"direction": "right"}), ("move more up", I.Feedback, {"direction": "up"}),
    ("move down", I.Feedback, {"direction": "down"}),
    ("turn more up", I.Feedback, {"motion": "turn", "direction": "up"}),
    ("tilt more down", I.Feedback, {"motion": "turn", "direction": "down"}),
    ("turn left", I.Feedback, {"motion": "turn", "direction": "left"}),
    ("turn more right", I.Feedback, {"motion": "turn", "direction": "right"}),
    ("roll more left", I.Feedback, {"motion": "roll", "direction": "left"}),
    ("roll right", I.Feedback, {"motion": "roll", "direction": "right"}),
    ("move faster", I.SpeedChange, {"faster": True}), ("move slower", I.SpeedChange, {"faster": False}),
]


@pytest.mark.parametrize("text,cls,fields", POSITIVE, ids=[p[0] for p in POSITIVE])
def test_family(grammar, text, cls, fields):
    intent = grammar.parse(text)
    assert type(intent) is cls, intent
    for key, value in fields.items():
        assert getattr(intent, key) == value, intent


def test_compound_answers_keep_their_order(grammar):
    intent = grammar.parse("it is a primitive subtask and the hand action is close gripper")
    assert isinstance(intent, I.Compound)
    assert [type(p) for p in intent.parts] == [I.StepsAre, I.HandActionsAre]
    assert intent.parts[1].actions == ("close",)
    intent = grammar.parse("the task name is lay out table and it has two steps")
    assert [type(p) for p in intent.parts] == [I.NameIs, I.StepsAre]
    assert intent.parts[0].name == "lay out table" and intent.parts[1].count == 2


@pytest.mark.parametrize("text", ["it is a primitive subtask and and there is no hand action",
                                  "it is a primitive subtask and and and the hand action is close gripper"])
def test_a_repeated_and_joins_two_answers_once(grammar, text):
    intent = grammar.parse(text)
    assert isinstance(intent, I.Compound)
    assert [type(p) for p in intent.parts] == [I.StepsAre, I.HandActionsAre]


@pytest.mark.parametrize("text", ["hi and and robot", "and and", "yes and and and no", "and"])
def test_stray_ands_are_not_understood_and_do_not_raise(grammar, text):
    assert isinstance(grammar.parse(text), I.Unparsed)


NEAR_MISSES = [
    "teleoperation system follow", "go to the stage", "start to pour", "tell me", "the task name is",
    "it has steps", "move more", "roll up", "hand action", "blah blah blah", "teach you", "robot robot robot",
    "the next segment belongs", "switch to", "go to its subtask",
]


@pytest.mark.parametrize("text", NEAR_MISSES)
def test_near_misses_are_not_understood(grammar, text):
    assert isinstance(grammar.parse(text), I.Unparsed)


def test_similar_utterances_land_in_different_families(grammar):
    assert isinstance(grammar.parse("stop"), I.Stop)
    assert isinstance(grammar.parse("stop pouring"), I.StopPour)
    assert isinstance(grammar.parse("stop here"), I.PauseHere)
    assert isinstance(grammar.parse("stop following me"), I.StopFollowing)
    assert isinstance(grammar.parse("next step"), I.SegmentationCue)
    assert isinstance(grammar.parse("go to its next subtask"), I.TreeNavigate)
    assert isinstance(grammar.parse("the next subtask is grasp knife"), I.NextSubtaskIs)
    assert isinstance(grammar.parse("it is ready"), I.Ready)
    assert isinstance(grammar.parse("it is pour juice"), I.NameIs)


def test_unknown_words_are_reported(grammar):
    intent = grammar.parse("please frobnicate the gizmo")
    assert isinstance(intent, I.Unparsed)
    assert intent.unknown_words == ("frobnicate", "gizmo")


NAMES = [
    ("lay out table", dict(action="lay out", object="table")),
    ("pick up knife", dict(action="pick up", object="knife", dir_prep=None)),
    ("move up knife", dict(action="move", dir_prep="up", object="knife", target=None)),
    ("place knife onto placemat", dict(action="place", object="knife", dir_prep="onto", target="placemat")),
    ("move knife down to placemat", dict(action="move", object="knife", dir_prep="down to", target="placemat")),
    ("move this fork from table to placemat",
     dict(action="move", modifier="this", object="fork", source="table", dir_prep="to", target="placemat")),
    ("place the knife onto table", dict(action="place", modifier="the", object="knife", target="table")),
    ("pick up the knife", dict(action="pick up", modifier="the", object="knife")),
    ("move bottle to cup", dict(action="move", object="bottle", target="cup")),
    ("approach knife", dict(action="approach", object="knife")),
]


@pytest.mark.parametrize("name,slots", NAMES, ids=[n for n, _ in NAMES])
def test_name_slots(grammar, name, slots):
    parsed = grammar.parse_name(name).as_dict()
    for key, value in slots.items():
        assert parsed[key] == value, parsed


@pytest.mark.parametrize("name", ["knife", "knife onto placemat", "pick up", "onto placemat", "wipe the table now"])
def test_names_breaking_the_syntax_are_refused(grammar, name):
    assert grammar.parse_name(name) is None


def test_learned_words_extend_the_grammar_without_editing_it():
    base = Vocabulary.load()
    before = Grammar(base)
    assert before.parse_name("burnish spoon") is None
    after = Grammar(base.with_words([("burnish", "action")]))
    assert after.parse_name("burnish spoon").action == "burnish"
    assert after.parse_name("burnish the teapot onto tray").target == "tray"


def test_numbers_as_words_and_digits(grammar):
    assert grammar.parse("it has 12 steps").count == 12
    assert grammar.parse("it has twelve steps").count == 12


def test_normalize_expands_contractions():
    assert normalize("I'd like to TEACH you a task!") == "i would like to teach you a task"
    assert normalize("No, it isn't.") == "no it is not"
    assert normalize("the object's colour") == "the object color"


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=80))
def test_parse_never_raises(text):
    intent = _FUZZ_GRAMMAR.parse(text)
    assert isinstance(intent, I.Intent)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from(sorted(Vocabulary.load().all_words() | {"is", "the", "and", "of", "to", "it"})),
                max_size=14))
def test_parse_never_raises_on_vocabulary_soup(words):
    assert isinstance(_FUZZ_GRAMMAR.parse(" ".join(words)), I.Intent)
    slots = _FUZZ_GRAMMAR.parse_name(" ".join(words))
    assert slots is None or slots.object is not None  # a name always names its object


_FUZZ_GRAMMAR = Grammar()
