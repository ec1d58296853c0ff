"""`teachbot demo-gen --task TASK --scene SCENE --seed N -o DEMO`: a synthetic demonstration."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def run(args) -> int:
    from teachbot.bench.synthetic_demo import generate
    from teachbot.tasks import load_task
    from teachbot.errors import TeachbotError
    from teachbot.hardware.scene import load_scene

    task = load_task(args.task)
    scene = load_scene(args.scene)
    try:
        record = generate(task, scene, int(args.seed))
    except ValueError as exc:
        raise TeachbotError(f"cannot demonstrate '{task.name}' in this scene: {exc}.") from None
    out = Path(args.output)
    out.write_text(json.dumps(record) + "\n", encoding="utf-8")
    truth = record["ground_truth"]["primitives"]
    print(f"wrote {out}: {len(record['samples']['t'])} samples at {record['rate_hz']:g} Hz, "
          f"{truth[-1]['end']:.1f} s, {len(truth)} primitive subtasks", file=sys.stderr)
    return 0
