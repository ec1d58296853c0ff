"""`teachbot replay FILE…`: one PASS/FAIL line per transcript, then 'N passed, N failed'."""

from __future__ import annotations

import sys
from pathlib import Path


def run(args) -> int:
    from teachbot.app import make_replayer

    observer = None
    if args.speak:
        from teachbot.hardware.audio import make_speaker

        speaker, note = make_speaker()
        if note:
            print(note, file=sys.stderr)

        def observer(kind, payload):
            if kind in ("reply", "said"):
                for line in payload.utterances if kind == "reply" else payload:
                    speaker.speak(line)
                    speaker.wait()

    replayer = make_replayer(observer=observer)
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
