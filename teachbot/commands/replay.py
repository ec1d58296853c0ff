"""`teachbot replay FILE…`: one PASS/FAIL line per transcript, then 'N passed, N failed'."""

from __future__ import annotations

from pathlib import Path


def run(args) -> int:
    from teachbot.app import make_replayer

    replayer = make_replayer()
    passed = failed = 0
    for name in args.files:
        outcome = replayer.run(Path(name))
        print(outcome.summary(), flush=True)
        if outcome.passed:
            passed += 1
        else:
            failed += 1
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0
