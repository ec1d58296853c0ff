"""``@expect`` lines: physical outcomes judged on the simulator's ground truth when the line is reached."""

import pytest

from teachbot.app import make_replayer
from teachbot.dialogue.expectations import Expectation, parse_expectation
from teachbot.errors import TeachbotError


@pytest.mark.parametrize("text, expected", [
    ("knife on placemat", Expectation("on", "knife", "placemat")),
    ("knife on placemat within 10 mm 3 deg", Expectation("on", "knife", "placemat", 10.0, 3.0)),
    ("Fork on placemat within 2.5 mm", Expectation("on", "fork", "placemat", 2.5)),
    ("beads in cup >= 80%", Expectation("beads", "cup", at_least=0.8)),
    ("bottle upright", Expectation("upright", "bottle")),
])
def test_expectations_are_read(text, expected):
    assert parse_expectation(text) == expected


@pytest.mark.parametrize("text", ["knife near placemat", "beads in cup >= 120%", "knife on placemat within mm",
                                  "", "upright"])
def test_a_malformed_expectation_says_the_forms(text):
    with pytest.raises(TeachbotError, match="@expect takes"):
        parse_expectation(text)


def _replay(tmp_path, text):
    path = tmp_path / "case.transcript"
    path.write_text(text, encoding="utf-8")
    return make_replayer().run(path)


def test_outcomes_are_judged_on_the_workcell(tmp_path):
    lay_out = "@scene lay_out_table_demo\nT: hi robot\n"
    assert _replay(tmp_path, lay_out + "@expect knife on table\n@expect fork on table\n").passed
    outcome = _replay(tmp_path, lay_out + "@expect knife on placemat\n")
    assert not outcome.passed and outcome.line == 3
    assert "the knife does not rest on the placemat" in outcome.summary()
    outcome = _replay(tmp_path, lay_out + "@expect knife on table within 10 mm 3 deg\n")
    assert not outcome.passed and "no taught placement" in outcome.summary()
    pour = "@scene pour_liquid_demo\nT: hi robot\n"
    assert _replay(tmp_path, pour + "@expect bottle upright\n@expect cup upright\n").passed
    outcome = _replay(tmp_path, pour + "@expect beads in cup >= 80%\n")
    assert not outcome.passed and "0% of the beads in the cup" in outcome.summary()
    outcome = _replay(tmp_path, pour + "@expect teapot upright\n")
    assert not outcome.passed and "there is no teapot in the workcell" in outcome.summary()


def test_an_expectation_needs_a_workcell(tmp_path):
    outcome = _replay(tmp_path, "T: hi robot\n@expect knife on table\n")
    assert not outcome.passed and "no workcell" in outcome.summary()
