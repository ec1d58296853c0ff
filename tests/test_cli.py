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
