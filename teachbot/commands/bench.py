"""`teachbot bench NAME [--json]`: each benchmark lives in ``teachbot/bench/NAME.py``.

A benchmark module provides ``measure(args) -> dict`` (the JSON object of the brief,
progress on stderr) and ``report(result) -> str`` (what was measured beside the
reference's figure, for people).
"""

from __future__ import annotations

import importlib
import json
import sys

from teachbot.errors import NotAvailableYet


def run(args) -> int:
    try:
        module = importlib.import_module("teachbot.bench." + args.name)
    except ModuleNotFoundError as exc:
        if exc.name == "teachbot.bench." + args.name:
            raise NotAvailableYet(f"the '{args.name}' benchmark is not available yet.") from None
        raise
    result = module.measure(args)
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        print(module.report(result))
    return 0
