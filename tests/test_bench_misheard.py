"""The misheard teacher of `teachbot bench dialogue`: the confusion channel, the careful teacher, and the
confidence-aware confirmation policy they exercise."""

import json
from pathlib import Path

import pytest

from teachbot.bench import misheard as M
from teachbot.bench.confusions import DATA_FILE, load, teacher_sentences
from teachbot.bench.dialogue import DATA, count_responses
from teachbot.dialogue.confirmation import ConfirmationPolicy
from teachbot.intents import TYPED, Hearing

LAY_OUT_TABLE = json.loads((DATA / "lay_out_table.json").read_text(encoding="utf-8"))
POUR_LIQUID = json.loads((DATA / "pour_liquid.json").read_text(encoding="utf-8"))
SURE = -0.001  # a score well above either confidence bar


@pytest.fixture(scope="module")
def env():
    e = M.Environment.build()
    yield e
    e.close()


@pytest.fixture(scope="module")
def model(env):
    return M.confusion_model(env)


class Script:
    """A channel that mishears chosen utterances (by their order among the teacher's) and hears the rest surely."""

    def __init__(self, wrong: dict[int, str | None], score: float = SURE) -> None:
        self.wrong, self.score, self.said = wrong, score, []

    def hear(self, sentence: str) -> M.Heard:
        self.said.append(sentence)
        k = len(self.said) - 1
        if k in self.wrong:
            return M.Heard(self.wrong[k], self.score, True)
        return M.Heard(sentence, self.score, False)


class Draws:
    """A random source giving fixed draws (the teacher notices when a draw is at least its miss rate)."""

    def __init__(self, values):
        self.values = list(values)

    def draw(self, event):
        return self

    def random(self):
        return self.values.pop(0) if self.values else 0.99


# ------------------------------------------------------------------------------------------- the stored data
def test_the_stored_confusions_are_the_held_out_voices_on_the_teachers_sentences():
    data = load(DATA_FILE)
    prov = data["provenance"]
    held = {f"{v}" for v in prov["held_out_voices"]}
    assert len(held) == 8 and not any(v.split(":")[1].startswith(("en-us@", "en-gb@")) for v in held)
    for row in data["held_out"]:  # every held-out clip by a held-out voice, none by a calibration one
        assert row["condition"].split("@")[0] in held
    for row in data["calibration"]:
        assert row["condition"].split("/")[0] in ("en-us@150", "en-gb@165")
    said = {r["said"] for r in data["held_out"]}
    assert set(teacher_sentences(LAY_OUT_TABLE)) | set(teacher_sentences(POUR_LIQUID)) == said
    assert prov["commit"] and prov["date"] and prov["command"].startswith("python -m teachbot.bench.confusions")


def test_the_channel_hears_right_at_no_errors_and_never_right_at_all_errors(model):
    sentences = teacher_sentences(LAY_OUT_TABLE)
    clean = M.ConfusionChannel(model, 0.0, "one")
    assert all(clean.hear(s).text == s for s in sentences)
    broken = M.ConfusionChannel(model, 1.0, "two")
    for s in sentences * 3:
        heard = broken.hear(s)
        assert heard.misheard
        assert heard.text is None or model.meaning(heard.text) != model.meaning(s)


def test_the_channel_mishears_at_about_the_rate_asked(model):
    channel = M.ConfusionChannel(model, 0.10, "three")
    sentences = teacher_sentences(LAY_OUT_TABLE)
    heard = [channel.hear(s) for _ in range(100) for s in sentences]
    rate = sum(h.misheard for h in heard) / len(heard)
    assert 0.08 < rate < 0.12
    assert any(h.text is None for h in heard if h.misheard)  # rejections ...
    assert any(h.text is not None for h in heard if h.misheard)  # ... and misrecognitions


# ------------------------------------------------------------------------------------------- the teacher
def test_heard_surely_the_adaptive_policy_needs_what_typed_answers_need(env):
    typed = count_responses(LAY_OUT_TABLE, "adaptive")["responses"]
    run = M.run_once(env, LAY_OUT_TABLE, "adaptive", Script({}).hear, M.CarefulTeacher(LAY_OUT_TABLE, 0.0, Draws([])))
    assert run["exact"] and run["responses"] == typed


def test_a_misheard_name_is_caught_at_the_read_back(env):
    channel = Script({6: "the subtask name is lay out cable"})  # the name of the second subtask, read back
    run = M.run_once(env, LAY_OUT_TABLE, "adaptive", channel.hear, M.CarefulTeacher(LAY_OUT_TABLE, 0.0, Draws([])))
    assert channel.said[6] == "the subtask name is lay out fork"
    assert channel.said[7] == "no that is wrong" and channel.said[8] == "the subtask name is lay out fork"
    assert run["exact"] and run["stored_errors"] == 0 and run["noticed"] == 1


def test_a_missed_wrong_read_back_is_stored(env):
    channel = Script({6: "the subtask name is lay out cable"})
    run = M.run_once(env, LAY_OUT_TABLE, "adaptive", channel.hear, M.CarefulTeacher(LAY_OUT_TABLE, 0.5, Draws([0.1])))
    assert not run["exact"] and run["stored_errors"] == 1 and run["missed"] == 1


def test_a_missed_step_count_is_put_right_when_the_robot_asks_about_a_subtask_that_does_not_exist(env):
    # Pour Liquid: the root's "three steps" heard as four and the read-back missed; the fourth subtask's question
    # is a wrong question, noticed: the teacher reviews the parent and gives its name and count again
    channel = Script({2: "it has four steps"})
    teacher = M.CarefulTeacher(POUR_LIQUID, 0.5, Draws([0.1, 0.9]))
    run = M.run_once(env, POUR_LIQUID, "always", channel.hear, teacher)
    assert "go to its parent subtask" in channel.said
    assert "the task name is pour liquid and it has three steps" in channel.said
    assert run["exact"] and run["stored_errors"] == 0


def test_a_correction_heard_as_yes_is_stored_by_always_but_taken_back_by_adaptive(env):
    # the name of the second subtask misheard, then the teacher's "no, that is wrong" heard as "yes"
    wrong = {6: "the subtask name is lay out cable", 7: "yes"}
    always = M.run_once(env, LAY_OUT_TABLE, "always", Script(wrong).hear,
                        M.CarefulTeacher(LAY_OUT_TABLE, 0.0, Draws([])))
    assert always["stored_errors"] == 1  # the misheard answer, confirmed by the misheard "no", cannot be taken back
    adaptive = M.run_once(env, LAY_OUT_TABLE, "adaptive", Script(wrong).hear,
                          M.CarefulTeacher(LAY_OUT_TABLE, 0.0, Draws([])))
    assert adaptive["exact"]  # read back without asking: the teacher says it again and it is taken back


# ------------------------------------------------------------------------------------------- the policy
def test_a_low_confidence_spoken_answer_is_confirmed_after_the_streak():
    policy = ConfirmationPolicy(mode="adaptive", streak=2, low_score=-0.0028, low_score_shape=-0.0025)
    policy.confirmed()
    policy.confirmed()
    assert not policy.should_confirm(["name"], Hearing(spoken=True, score=-0.0020))
    assert policy.should_confirm(["name"], Hearing(spoken=True, score=-0.0030))
    assert policy.should_confirm(["name"], Hearing(spoken=True, score=None))
    assert not policy.should_confirm(["name"], TYPED)  # typed input counts as confident


def test_step_counts_are_confirmed_more_readily_than_names():
    policy = ConfirmationPolicy(mode="adaptive", streak=0, low_score=-0.0028, low_score_shape=-0.0025)
    between = Hearing(spoken=True, score=-0.0026)
    assert policy.should_confirm(["steps"], between)
    assert not policy.should_confirm(["name"], between)


def test_a_caught_misrecognition_brings_explicit_questions_back_for_a_few_answers():
    policy = ConfirmationPolicy(mode="adaptive", streak=0, after_correction=3)
    sure = Hearing(spoken=True, score=SURE)
    assert not policy.should_confirm(["name"], sure)
    policy.rejected(misheard=True)
    for _ in range(3):
        assert policy.should_confirm(["name"], sure)
        policy.confirmed()
    assert not policy.should_confirm(["name"], sure)
    policy.rejected(misheard=False)  # a proposal turned down is no mishearing
    assert not policy.should_confirm(["name"], sure)


RECORDED = Path(__file__).resolve().parent / "data" / "speech" / "recorded"
"""Recorded espeak-ng and flite output for the quick runs below (``tts.RECORDINGS_ENV``): they run where
neither is installed."""


def test_the_confusions_are_regenerated_by_their_command(tmp_path, monkeypatch):
    from teachbot.bench.confusions import CORRECTION, main
    from teachbot.hardware.audio.tts import RECORDINGS_ENV

    monkeypatch.setenv(RECORDINGS_ENV, str(RECORDED))

    out = tmp_path / "confusions.json"
    assert main(["--quick", "-o", str(out)]) == 0
    data = load(out)
    assert data["provenance"]["quick"] and len(data["held_out"]) == 3 and len(data["calibration"]) == 6
    assert {r["said"] for r in data["held_out"]} >= {CORRECTION}
    held = set(data["provenance"]["held_out_voices"])
    assert all(r["condition"].split("@")[0] in held for r in data["held_out"])


def test_the_real_channel_quick_mode_speaks_and_recognizes_the_answers(capsys, monkeypatch):
    from teachbot.bench.misheard_real import main
    from teachbot.hardware.audio.tts import RECORDINGS_ENV

    monkeypatch.setenv(RECORDINGS_ENV, str(RECORDED))

    assert main(["--quick"]) == 0
    out = capsys.readouterr().out
    result = json.loads(out)
    cell = result["tasks"]["pour_liquid"]["adaptive"]
    assert result["channel"] == "real" and cell["runs"] == 1
    assert 1 <= cell["responses"] <= 6  # at most the answers the quick mode allows
    assert 0.0 <= cell["measured_utterance_error_rate"] <= 1.0


# ------------------------------------------------------------------------------------------- common random numbers
def test_the_same_key_gives_the_same_utterance_the_same_fate_whatever_was_said_before(model):
    sentences = teacher_sentences(POUR_LIQUID)
    one = M.ConfusionChannel(model, 0.5, "seed-7")
    first = [one.hear(s) for s in sentences]
    other = M.ConfusionChannel(model, 0.5, "seed-7")
    other.hear("yes it is")  # another policy says more "yes" in between: the answers' fates do not move
    other.hear("yes it is")
    second = [other.hear(s) for s in sentences if s != "yes it is"]
    assert [h for s, h in zip(sentences, first) if s != "yes it is"] == second
    assert any(h.misheard for h in first) and not all(h.misheard for h in first)


def test_a_higher_error_rate_mishears_every_utterance_a_lower_one_mishears(model):
    sentences = teacher_sentences(LAY_OUT_TABLE) * 4
    low_channel, high_channel = M.ConfusionChannel(model, 0.05, "k"), M.ConfusionChannel(model, 0.20, "k")
    low = [low_channel.hear(s).misheard for s in sentences]
    high = [high_channel.hear(s).misheard for s in sentences]
    assert sum(high) > sum(low) > 0
    assert all(h for lo, h in zip(low, high) if lo)


def test_a_wrong_answer_is_missed_alike_read_back_or_asked():
    # the same seeded teacher checks the same wrong answer: once read back (adaptive), once asked (always)
    draws_a, draws_b = M.KeyedDraws("teacher-x"), M.KeyedDraws("teacher-x")
    event = M._event({((1,), "name")}, {((1,), "name"): "lay out cable"})
    asked = M._event({((1,), "name")}, {((1,), "name"): "lay out cable"})
    draws_b.draw(("question", ()))  # other checks in between do not shift it
    assert draws_a.draw(event).random() == draws_b.draw(asked).random()
    assert draws_a.draw(event).random() != M.KeyedDraws("teacher-x").draw(event).random()  # a second check: new draw


def test_the_paired_interval_is_students_t_over_the_per_seed_differences():
    out = M.paired([0, 0, 0, 0], [1, 0, 1, 0])
    # by hand: differences 1 0 1 0, mean 0.5, sd 0.57735, t(0.975, 3 df) = 3.1824, half width 0.9187
    assert out["mean"] == 0.5 and out["runs"] == 4 and out["higher"] == 2 and out["lower"] == 0
    assert out["ci95"][0] == pytest.approx(-0.4187, abs=1e-3) and out["ci95"][1] == pytest.approx(1.4187, abs=1e-3)
    low, high = M.share_interval(50, 50)
    assert high == 1.0 and low == pytest.approx(0.9289, abs=1e-3)  # Clopper-Pearson: 0.025 ** (1 / 50)


def test_the_margin_over_the_recognizers_threshold_decides_when_there_is_one():
    policy = ConfirmationPolicy(mode="adaptive", streak=0, low_margin=0.0001, low_margin_shape=0.0002,
                                low_score=-0.0028, low_score_shape=-0.0025)
    assert policy.should_confirm(["name"], Hearing(spoken=True, score=-0.001, margin=0.00005))
    assert not policy.should_confirm(["name"], Hearing(spoken=True, score=-0.0035, margin=0.00015))
    assert policy.should_confirm(["steps"], Hearing(spoken=True, score=-0.0035, margin=0.00015))
    # no threshold applied (no margin): the score bar
    assert policy.should_confirm(["name"], Hearing(spoken=True, score=-0.0030))
    assert not policy.should_confirm(["name"], Hearing(spoken=True, score=-0.0020))


def test_the_dialogue_hears_the_margin_of_the_recognition():
    from teachbot.hardware.audio.base import Recognition
    from teachbot.voice_side import hearing_of

    heard = hearing_of(Recognition(text="yes", score=-0.0020, threshold=-0.0031))
    assert heard.spoken and heard.score == -0.0020 and heard.margin == pytest.approx(0.0011)
    assert hearing_of(Recognition(text=None)).margin is None


def test_the_block_alone_pairs_the_policies_on_the_same_seeds(capsys):
    from teachbot.bench.misheard_report import main

    assert main(["--seeds", "1", "--task", "pour_liquid", "--rates", "", "--json"]) == 0
    block = json.loads(capsys.readouterr().out)
    assert block["first_seed"] == M.REPORTED_FIRST_SEED and block["seeds"] == 1
    cells = block["tasks"]["pour_liquid"]
    assert set(cells) == {"always", "adaptive"} and set(cells["always"]) == {"clean"}
    assert cells["adaptive"]["clean"]["responses"] < cells["always"]["clean"]["responses"]
    d = block["paired"]["pour_liquid"]["clean"]["adaptive"]["responses"]
    assert d["runs"] == 1 and d["mean"] < 0

