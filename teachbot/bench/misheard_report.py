"""`teachbot bench dialogue`'s ``misheard`` block on its own (``bench.misheard``), with as many seeds as asked.

``python -m teachbot.bench.misheard_report [--seeds N] [--first-seed S] [--task T] [--rates R] [--miss M] [--json]``
runs both confirmation policies through the confusion channel on the same seeded draws and prints the block's
report (or its JSON), with each row's paired difference (adaptive minus always) and its 95 % confidence interval.
The reported seeds start at ``misheard.REPORTED_FIRST_SEED`` (1000); parameters are tuned on seeds under it.
"""

from __future__ import annotations

from pathlib import Path

from teachbot.bench.misheard import ERROR_RATES, MISS_RATES, POLICIES, REPORTED_FIRST_SEED, measure_block, report_block


def main(argv=None) -> int:
    """``python -m teachbot.bench.misheard_report``: the block alone, with more seeds or fewer rows than
    ``bench dialogue``."""
    import argparse
    import json
    import sys

    from teachbot.bench.dialogue import DATA, count_responses

    parser = argparse.ArgumentParser(prog="python -m teachbot.bench.misheard_report", description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=50, help="seeded runs per row (default 50)")
    parser.add_argument("--first-seed", type=int, default=REPORTED_FIRST_SEED)
    parser.add_argument("--task", action="append", choices=("lay_out_table", "pour_liquid"))
    parser.add_argument("--rates", default=",".join(str(r) for r in ERROR_RATES), help="utterance error rates")
    parser.add_argument("--miss", default=",".join(str(m) for m in MISS_RATES), help="miss rates of the teacher")
    parser.add_argument("--rows", help="instead of --rates and --miss: rows such as 10_0,10_10,10_10p (error %% _ "
                                         "miss %%, p: the teacher never misses a direct question), run one by one")
    parser.add_argument("--out", type=Path, help="also write the JSON here after every row (a long run's progress)")
    parser.add_argument("--json", action="store_true", help="print the block as one JSON object")
    args = parser.parse_args(argv)
    tasks = args.task or ["lay_out_table", "pour_liquid"]
    structures = {t: json.loads((DATA / f"{t}.json").read_text(encoding="utf-8")) for t in tasks}
    typed = {t: {p: count_responses(s, p)["responses"] for p in POLICIES} for t, s in structures.items()}
    command = "python -m teachbot.bench.misheard_report " + " ".join(argv if argv is not None else sys.argv[1:])

    def progress(message):
        print(message, file=sys.stderr, flush=True)

    if args.rows:
        block = None
        for row in args.rows.split(","):
            rate, miss = row.rstrip("p").split("_")
            part = measure_block(structures, typed, seeds=args.seeds, first_seed=args.first_seed, progress=progress,
                                 rows=[(int(rate) / 100, int(miss) / 100, not row.endswith("p"))])
            if block is None:
                block = part
            else:
                for task in tasks:
                    for policy in POLICIES:
                        block["tasks"][task][policy].update(part["tasks"][task][policy])
                    block["paired"][task].update(part["paired"][task])
            block["command"] = command
            if args.out:
                args.out.write_text(json.dumps(block) + "\n", encoding="utf-8")
    else:
        block = measure_block(structures, typed, seeds=args.seeds, first_seed=args.first_seed,
                              error_rates=tuple(float(r) for r in args.rates.split(",") if r),
                              miss_rates=tuple(float(m) for m in args.miss.split(",") if m), progress=progress)
        block["command"] = command
        if args.out:
            args.out.write_text(json.dumps(block) + "\n", encoding="utf-8")
    print(json.dumps(block) if args.json else report_block(block))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
