import subprocess
import sys

import pytest

from teachbot.cli import build_parser, main


def test_options_accepted_after_the_subcommand():
    args = build_parser().parse_args(["knowledge", "objects", "--json", "--db", "x.sqlite"])
    assert args.json is True and args.db == "x.sqlite"


def test_options_before_the_subcommand_survive():
    args = build_parser().parse_args(["--db", "y.sqlite", "knowledge", "tasks"])
    assert args.db == "y.sqlite" and args.json is False


def test_unknown_benchmark_name_is_refused_by_argparse(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "nonsense"])


def test_errors_are_one_friendly_line_and_exit_code_2(tmp_path, capsys):
    assert main(["knowledge", "task", "no", "such", "task", "--db", str(tmp_path / "kb.sqlite")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("teachbot: ") and "no task called 'no such task'" in err and "Traceback" not in err


def test_help_runs_as_a_program():
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for name in ("demo", "replay", "learn", "demo-gen", "knowledge", "listen", "bench"):
        assert name in out.stdout


def test_teachbot_db_names_the_knowledge_base_unless_db_does(tmp_path, monkeypatch, capsys):
    from teachbot.app import open_knowledge_base

    named = tmp_path / "from_env.sqlite"
    kb = open_knowledge_base(named)
    kb.create_task("serve water")
    kb.close()
    monkeypatch.setenv("TEACHBOT_DB", str(named))
    assert main(["knowledge", "tasks", "--json"]) == 0
    assert "serve water" in capsys.readouterr().out
    assert main(["knowledge", "tasks", "--json", "--db", str(tmp_path / "other.sqlite")]) == 0
    assert "serve water" not in capsys.readouterr().out


def test_a_server_that_is_down_at_start_is_one_clear_line(tmp_path):
    import os

    url = f"postgresql://teacher@/teachbot?host={tmp_path}"  # nothing listens in that folder
    env = {**os.environ, "XDG_DATA_HOME": str(tmp_path / "data"), "XDG_STATE_HOME": str(tmp_path / "state")}
    for argv in (["--db", url, "--text-only"], ["knowledge", "tasks", "--db", url]):
        out = subprocess.run([sys.executable, "-m", "teachbot.cli", *argv], input="hi robot\n", capture_output=True,
                             text=True, env=env, timeout=300)
        assert out.returncode == 2, out.stderr
        lines = [line for line in out.stderr.splitlines() if line.startswith("teachbot: ")]
        assert len(lines) == 1 and "cannot reach the knowledge base server" in lines[0], out.stderr
        assert "Traceback" not in out.stdout + out.stderr


def test_a_usage_error_with_json_is_a_json_error_on_stdout(capsys):
    import json

    with pytest.raises(SystemExit) as stopped:
        main(["bench", "no-such-bench", "--json"])
    assert stopped.value.code == 2
    out = capsys.readouterr()
    assert "invalid choice: 'no-such-bench'" in json.loads(out.out)["error"] and out.err == ""
    with pytest.raises(SystemExit):
        main(["bench", "no-such-bench"])  # without --json: argparse's usage on stderr, as usual
    out = capsys.readouterr()
    assert out.out == "" and "invalid choice" in out.err


def test_output_read_by_a_reader_that_stops_early_ends_quietly():
    """``teachbot replay … | head -1``: when the reader closes the pipe, no error line, the shell's status."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    transcripts = sorted(str(p) for p in (root / "transcripts").glob("*.transcript"))[:2]
    child = subprocess.Popen([sys.executable, "-m", "teachbot.cli", "replay", *transcripts], cwd=root,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = child.stdout.readline()
    child.stdout.close()  # as head does after its line
    err = child.stderr.read()
    child.wait(timeout=300)
    assert first.startswith("PASS")
    assert child.returncode == 141, err
    assert err == ""
