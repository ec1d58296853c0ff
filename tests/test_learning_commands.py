"""`teachbot demo-gen` and `teachbot learn` as a teacher runs them."""

import json

from teachbot.cli import main


def test_demo_gen_then_learn_json(tmp_path, capsys):
    demo = tmp_path / "demo.json"
    assert main(["demo-gen", "--task", "lay_out_table", "--scene", "lay_out_table_demo", "--seed", "2",
                 "-o", str(demo)]) == 0
    record = json.loads(demo.read_text())
    assert record["format"] == "teachbot-demonstration/1"
    assert [p["name"] for p in record["ground_truth"]["primitives"]][:2] == ["approach knife", "grasp knife"]
    capsys.readouterr()
    assert main(["learn", str(demo), "--task", "lay_out_table", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    result = json.loads(out[0])
    assert set(result) >= {"success", "score", "segmentation_points", "removed_points", "episodes",
                           "assignment", "objects", "primitive_skills", "seconds"}
    assert result["success"] is True
    assert [a["primitive"] for a in result["assignment"]][-1] == "place fork onto placemat"
    assert all(set(e) == {"start", "end", "p_valid"} for e in result["episodes"])
    assert all(set(o) == {"name", "engaged_at", "name_inferred"} for o in result["objects"])


def test_learn_plots_and_plain_words(tmp_path, capsys):
    demo = tmp_path / "pour.json"
    assert main(["demo-gen", "--task", "pour_liquid", "--scene", "pour_liquid_demo", "--seed", "1",
                 "-o", str(demo)]) == 0
    plots = tmp_path / "plots"
    assert main(["learn", str(demo), "--task", str(tmp_path / ".." / "missing.json")]) == 2
    assert "cannot find the task" in capsys.readouterr().err
    assert main(["learn", str(demo), "--task", "pour liquid", "--plot", str(plots)]) == 0
    text = capsys.readouterr().out
    assert "pour" in text and "move this bottle to cup" in text
    assert sorted(p.name for p in plots.iterdir()) == ["blending.png", "msv.png", "phases.png", "trajectory.png",
                                                      "votes.png"]


def test_learn_reports_a_broken_record_by_key(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "teachbot-demonstration/1", "rate_hz": 50}))
    assert main(["learn", str(bad), "--task", "pour_liquid"]) == 2
    err = capsys.readouterr().err
    assert "robot_start" in err and "Traceback" not in err


def test_learn_command_takes_step_recordings(tmp_path, capsys):
    """`run` reads SUBTASK=FILE step recordings (the option itself lives in the CLI parser)."""
    from argparse import Namespace

    import pytest

    from teachbot.commands.learn import run, step_recordings
    from teachbot.errors import TeachbotError

    whole, step = tmp_path / "whole.json", tmp_path / "step.json"
    assert main(["demo-gen", "--task", "pour_liquid", "--scene", "pour_liquid_demo", "--seed", "3",
                 "-o", str(whole)]) == 0
    assert main(["demo-gen", "--task", "pour_liquid", "--scene", "pour_liquid_demo", "--seed", "8",
                 "-o", str(step)]) == 0
    capsys.readouterr()
    steps = step_recordings([f"pour  liquid={step}"])
    assert steps[0].subtask == "pour liquid" and steps[0].demo.n > 100
    with pytest.raises(TeachbotError):
        step_recordings([str(step)])
    args = Namespace(demo=str(whole), task="pour_liquid", json=True, plot=None, step=[f"pour liquid={step}"])
    assert run(args) == 0
    assert json.loads(capsys.readouterr().out)["success"] is True
    with pytest.raises(TeachbotError):
        run(Namespace(demo=str(whole), task="pour_liquid", json=True, plot=None, step=[f"juggle={step}"]))
