"""Command-line entry point: ``teachbot`` and its subcommands (see README and the design brief).

Heavy modules (pybullet, speech engines, matplotlib) are imported inside the
subcommand that needs them, so start-up to the first prompt stays fast.
"""

from __future__ import annotations

import argparse
import sys

from teachbot.stages.names import NAMED_STAGES as STAGE_NAMES

BENCH_NAMES = ("dialogue", "segmentation", "adaptation", "asr", "sim", "vision", "latency", "robustness", "knowledge", "reuse")


#: the options a subcommand uses, accepted after it as well as before it (brief, "Command line")
_SHARED = {
    "db": (("--db",), dict(metavar="PATH|URL", default=None,
                           help="knowledge base: a file, or a shared one on a PostgreSQL server as "
                                "postgresql://user@host:port/dbname (default: $TEACHBOT_DB, else "
                                "teachbot.sqlite in your data directory)")),
    "json": (("--json",), dict(action="store_true", default=False,
                               help="print machine-readable JSON on stdout (errors too, as {\"error\": …})")),
    "text_only": (("--text-only",), dict(action="store_true", default=False, help="print replies only, never speak them")),
    "speak": (("--speak",), dict(action="store_true", default=False, help="speak the robot's lines aloud")),
    "confirm": (("--confirm",), dict(choices=("always", "adaptive"), default="adaptive",
                                     help="confirmation policy in the task introduction (default: adaptive)")),
    "debug": (("--debug",), dict(action="store_true", default=False,
                                 help="print what went wrong in full (tracebacks) on stderr")),
    "vosk_model": (("--vosk-model",), dict(metavar="DIR", default=None,
                                          help="recognize speech with this Vosk model folder instead of PocketSphinx "
                                               "(also TEACHBOT_VOSK_MODEL)")),
    "voice_profile": (("--voice-profile",), dict(metavar="FILE", default=None,
                                                help="hear speech with the model adapted to your voice: a profile "
                                                     "made by 'teachbot enroll' (also TEACHBOT_VOICE_PROFILE)")),
}


def _options(parser: argparse.ArgumentParser, names: tuple[str, ...], *, suppress: bool) -> None:
    """Add the shared options ``names``. Sub-parsers use ``SUPPRESS`` defaults so a value given before
    the subcommand is not overwritten by the sub-parser's default."""
    for name in names:
        flags, kwargs = _SHARED[name]
        kwargs = dict(kwargs)
        if suppress:
            kwargs["default"] = argparse.SUPPRESS
        parser.add_argument(*flags, **kwargs)


class _Parser(argparse.ArgumentParser):
    """argparse, whose usage errors are ``{"error": …}`` on stdout when ``json_errors`` (``--json`` given)."""

    json_errors = False

    def error(self, message: str):
        if self.json_errors:
            import json

            print(json.dumps({"error": f"{self.prog}: {message}"}))
            self.exit(2)
        super().error(message)


def build_parser(json_errors: bool = False) -> argparse.ArgumentParser:
    from teachbot import __version__

    parser_class = type("Parser", (_Parser,), {"json_errors": json_errors})
    parser = parser_class(
        prog="teachbot",
        description="Teach a simulated robot arm object-manipulation tasks by talking to it and showing it once. "
                    "Without a subcommand, starts the interactive teaching session (type what you would say).",
    )
    parser.add_argument("--version", action="version", version=f"teachbot {__version__}")
    _options(parser, tuple(_SHARED), suppress=False)
    parser.add_argument("--voice", action="store_true", help="listen to the microphone as well as the keyboard")
    parser.add_argument("--gui", action="store_true", help="open the PyBullet window of the simulated arm")
    parser.add_argument("--record", metavar="FILE", help="write this session as a replayable transcript")
    parser.add_argument("--scheme", choices=("I", "II"), default="II",
                        help="blending scheme for practice and execution (reference §3.3.4; default II)")
    parser.add_argument("--udp", type=int, metavar="PORT",
                        help="follow hand poses from an external tracker: JSON datagrams "
                             '{"pose": [x,y,z,qx,qy,qz,qw], "grip": 0|1} on 127.0.0.1:PORT '
                             "(default: the keyboard)")
    parser.add_argument("--scene", metavar="SCENE", default="lay_out_table_demo",
                        help="the workcell to lay out: a scene name (e.g. pour_liquid_demo, lay_out_table_setup_3) "
                             "or a teachbot-scene/1 file (default: lay_out_table_demo)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="subcommands", parser_class=parser_class)

    def add(name: str, help_text: str, options: tuple[str, ...]) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        _options(p, (*options, "debug"), suppress=True)
        return p

    add("demo", "a narrated end-to-end teaching of Lay out Table from a bundled transcript", ("text_only",))

    p = add("replay", "replay transcripts as tests: one PASS/FAIL line per file, then 'N passed, N failed' "
                      "(each on a fresh knowledge base of its own)", ("speak",))
    p.add_argument("files", nargs="+", metavar="FILE", help="transcript files")

    p = add("learn", "learn a task offline from a recorded demonstration", ("db", "json"))
    p.add_argument("demo", metavar="DEMO", help="teachbot-demonstration/1 JSON file")
    p.add_argument("--task", required=True, metavar="TASK",
                   help="a teachbot-task/1 file, or a task's name: the knowledge base's task of that name "
                        "first, else the bundled example")
    p.add_argument("--plot", metavar="DIR", help="write plots of the learning result into DIR")
    p.add_argument("--step", action="append", default=[], metavar="SUBTASK=FILE",
                   help="a step-by-step recording of one subtask (repeatable)")

    p = add("demo-gen", "generate a synthetic human-like demonstration with ground truth", ())
    p.add_argument("--task", required=True, metavar="TASK", help="a teachbot-task/1 file or a bundled task name")
    p.add_argument("--scene", required=True, metavar="SCENE", help="a scene name or a teachbot-scene/1 file")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="the teacher's random seed (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="DEMO", help="the demonstration record to write")

    p = add("knowledge", "inspect the knowledge base (never changes it); export a task with everything it needs "
                         "to a bundle file, or its demonstrations as a LeRobot dataset; import a bundle into "
                         "this knowledge base", ("db", "json"))
    p.add_argument("what", choices=("objects", "tasks", "task", "demonstration", "export", "import",
                                    "export-dataset"),
                   metavar="WHAT", help="objects | tasks | task NAME | demonstration NAME | export NAME -o FILE "
                                        "(a teachbot-task-bundle/1) | import FILE (asks before it replaces "
                                        "anything) | export-dataset NAME -o DIR (the task's demonstrations as a "
                                        "LeRobotDataset v3.0)")
    p.add_argument("name", nargs="*", default=[], metavar="NAME",
                   help="the task's name (for 'task', 'demonstration', 'export' and 'export-dataset'), the bundle "
                        "(for 'import')")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="for 'demonstration': write the task's latest demonstration record to FILE; "
                        "for 'export': the bundle file to write; for 'export-dataset': the dataset's folder")
    p.add_argument("--replace", action="store_true",
                   help="for 'import': replace a task of the same name and objects it describes otherwise, "
                        "without asking")

    p = add("listen", "recognize a WAV clip through a stage's grammar: words on line 1, intent on line 2",
            ("vosk_model", "voice_profile"))
    p.add_argument("wav", metavar="FILE.wav")
    p.add_argument("--stage", choices=STAGE_NAMES, default="greeting", metavar="STAGE",
                   help=f"the stage whose grammar hears it: {', '.join(STAGE_NAMES)} (default: greeting)")

    p = add("enroll", "learn your voice once from sentences you say (--microphone) or recorded: writes a voice "
                      "profile that --voice-profile then hears you with", ())
    p.add_argument("recordings", metavar="DIR", nargs="?",
                   help="a folder of recordings (WAV or FLAC, any rate) and sentences.txt: one line per "
                        "recording, the file name, a tab, the sentence it says")
    p.add_argument("-o", "--output", metavar="FILE", help="the voice profile to write")
    p.add_argument("--sentences", action="store_true",
                   help="print the sentences to record (one per line) and stop")
    p.add_argument("--microphone", action="store_true",
                   help="instead of DIR: ask for each sentence and hear it from the microphone")

    p = add("bench", "run a benchmark and print what it measured beside the reference's figure", ("json",))
    p.add_argument("name", choices=BENCH_NAMES, metavar="NAME", help=", ".join(BENCH_NAMES))
    p.add_argument("--setups", metavar="LIST", help="adaptation: only these setups, e.g. 1,3,7 (default: all ten)")
    p.add_argument("--server", metavar="URL",
                   help="knowledge: the PostgreSQL database to measure on, postgresql://user@host:port/dbname "
                        "(default: a temporary server from the pgserver wheel)")
    p.add_argument("--quick", action="store_true", help="a short run with the same keys (the test suite runs it)")
    p.add_argument("--development", action="store_true",
                   help="segmentation: only the development seeds, on which the learner is tuned")
    p.add_argument("--cache", metavar="DIR",
                   help="segmentation: keep the teleoperated recordings in DIR and reuse them while the "
                        "recording code is unchanged")
    return parser


SIGPIPE_STATUS = 141
"""The exit status when whatever read the output stopped reading (a shell's 128 + SIGPIPE)."""


def main(argv: list[str] | None = None) -> int:
    given = sys.argv[1:] if argv is None else argv
    parser = build_parser(json_errors="--json" in given)
    args = parser.parse_args(given)
    import os

    if getattr(args, "db", None) is None and os.environ.get("TEACHBOT_DB"):
        args.db = os.environ["TEACHBOT_DB"]  # the knowledge base every command uses unless --db names one
    from teachbot import diagnostics

    diagnostics.configure(debug=args.debug)
    try:
        import importlib

        module = importlib.import_module("teachbot.commands." + (args.command or "repl").replace("-", "_"))
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print("\nBye.", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader left (``teachbot … | head``): stop quietly, as a shell tool does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more to flush at exit
        return SIGPIPE_STATUS
    except Exception as exc:  # never a traceback for a teacher (unless asked for with --debug)
        import logging

        from teachbot.errors import describe

        logging.getLogger("teachbot").debug("the command failed", exc_info=True)
        if getattr(args, "json", False):
            import json

            print(json.dumps({"error": describe(exc)}))
        else:
            print(f"teachbot: {describe(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
