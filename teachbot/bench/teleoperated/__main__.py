"""``python -m teachbot.bench.teleoperated --task TASK --scene SCENE --seed N -o DEMO``:
record one teleoperated demonstration (with its physical ground truth) to a file.

TASK is a bundled task (``lay_out_table``, ``pour_liquid``, ``lay_out_table_training_video``),
one of the corpus' own structures (``make_table``, ``layout_table_fine``, ``set_the_table``,
``serve_juice``) or a ``teachbot-task/1`` file. ``--corpus`` lists the benchmark's corpus.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from teachbot.bench.teleoperated import record as rec
from teachbot.bench.teleoperated.operator import DemonstrationFailed

OWN = {"make_table": rec.make_table, "layout_table_fine": rec.layout_table_fine,
       "set_the_table": rec.set_the_table, "serve_juice": rec.serve_juice, "lay_out_knife": rec.lay_out_knife}


def _task(spec: str) -> dict:
    key = "_".join(spec.lower().removesuffix(".json").split())
    if key in OWN:
        return OWN[key]()
    if (rec._TASKS / f"{key}.json").is_file():
        return rec._bundled(key)
    path = Path(spec)
    if not path.is_file():
        raise SystemExit(f"cannot find the task '{spec}': give a teachbot-task/1 file or one of: "
                         + ", ".join(sorted([*OWN, *(p.stem for p in rec._TASKS.glob('*.json'))])))
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise SystemExit(f"{path} is not a UTF-8 JSON file.") from None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m teachbot.bench.teleoperated", description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", metavar="TASK")
    ap.add_argument("--scene", metavar="SCENE", default="lay_out_table_demo")
    ap.add_argument("--seed", type=int, default=0, metavar="N")
    ap.add_argument("-o", "--output", metavar="DEMO")
    ap.add_argument("--rate-hz", type=float, default=50.0)
    ap.add_argument("--beads", type=int, default=0, help="beads in the bottle (default 0: a fast pour)")
    ap.add_argument("--regrasp", action="store_true", help="force a re-grasp of every object")
    ap.add_argument("--corpus", action="store_true", help="list the benchmark's corpus and exit")
    args = ap.parse_args(argv)
    if args.corpus:
        for label, task, scene, seed in rec.teleoperated_corpus():
            print(f"{label}\t{task['name']}\t{scene}\t{seed}")
        return 0
    if not args.task or not args.output:
        ap.error("--task and -o are required")
    overrides = {"regrasp_prob": 1.0} if args.regrasp else None
    start = time.process_time()
    try:
        record = rec.record_teleoperated(_task(args.task), args.scene, args.seed, rate_hz=args.rate_hz,
                                         beads=args.beads, overrides=overrides)
    except (ValueError, DemonstrationFailed) as exc:
        print(f"cannot demonstrate it: {exc}", file=sys.stderr)
        return 1
    Path(args.output).write_text(json.dumps(record) + "\n", encoding="utf-8")
    truth = record["ground_truth"]["primitives"]
    print(f"wrote {args.output}: {len(record['samples']['t'])} samples, {truth[-1]['end']:.1f} s, "
          f"{len(truth)} primitive subtasks, {len(record['events'])} events "
          f"({time.process_time() - start:.1f} s CPU)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
