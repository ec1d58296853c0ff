"""Choosing the adaptive policy's parameters for the misheard teacher, on tuning seeds only.

``python -m teachbot.bench.misheard_tune [--seeds N] [--task T] [--variant NAME] [--rows R]`` runs variants of the
adaptive confirmation policy (``dialogue.confirmation.ConfirmationPolicy``: confidence bars, explicit questions
after a caught mishearing) beside the always-confirm policy through the confusion channel of ``bench.misheard``,
on seeds ``0 .. N-1``: disjoint from the reported seeds of ``teachbot bench dialogue`` (``REPORTED_FIRST_SEED``,
1000 on). The confidence bars themselves are read from the calibration voices' block of the confusion file
(``dialogue.confirmation``); what is chosen here is which of those rules and how many explicit answers after a
catch. Prints one JSON object (progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import partial

from teachbot.dialogue.confirmation import ConfirmationPolicy

def calibration_bar(share: float, data: dict | None = None) -> float:
    """The margin under which ``share`` of the calibration voices' right recognitions fall (midway between two
    measured margins): a bar that asks about that share of right answers on material the channel never uses."""
    from teachbot.bench import misheard as M
    from teachbot.bench.confusions import load

    data = data if data is not None else load()
    env = M.Environment.build()
    try:
        model = M.ConfusionModel(data["calibration"], M.confusion_model(env, data).meaning)
        margins = sorted(m for v in model.right_scores.values() for _, m in v if m is not None)
    finally:
        env.close()
    k = round(share * len(margins))
    if k <= 0:
        return margins[0] - 1e-6
    return (margins[k - 1] + margins[min(k, len(margins) - 1)]) / 2


def margin_variant(name_share: float, shape_share: float, after_correction: int) -> dict:
    return {"low_score": None, "low_score_shape": None, "low_margin": round(calibration_bar(name_share), 7),
            "low_margin_shape": round(calibration_bar(shape_share), 7), "after_correction": after_correction,
            "shares": [name_share, shape_share]}


NO_BAR = {"low_score": None, "low_score_shape": None, "low_margin": None, "low_margin_shape": None}
VARIANT_SPECS: dict[str, tuple] = {
    "no_bar_k1": ("none", 1), "no_bar_k3": ("none", 3), "score_bars_k3": ("score", 3),
    "m02_10_k1": (0.025, 0.10, 1), "m02_10_k3": (0.025, 0.10, 3), "m02_05_k3": (0.025, 0.05, 3), "m05_15_k3": (0.05, 0.15, 3),
    "m10_k1": (0.10, 0.20, 1), "m10_20_k3": (0.10, 0.20, 3), "m15_k1": (0.15, 0.25, 1), "m15_k3": (0.15, 0.25, 3), "m25_k1": (0.25, 0.35, 1),
}


def variant(name: str) -> dict:
    spec = VARIANT_SPECS[name]
    if spec[0] == "none":
        return {**NO_BAR, "after_correction": spec[1]}
    if spec[0] == "score":  # the raw-score bars of before (LOW_SCORE, LOW_SCORE_SHAPE)
        return {"low_margin": None, "low_margin_shape": None, "after_correction": spec[1]}
    return margin_variant(*spec)
ROWS = {"10_0": (0.10, 0.0, True), "10_10": (0.10, 0.10, True), "5_10": (0.05, 0.10, True),
        "20_10": (0.20, 0.10, True), "0": (0.0, 0.0, True)}


def variant_policy(kwargs: dict) -> ConfirmationPolicy:
    return ConfirmationPolicy(mode="adaptive", **{k: v for k, v in kwargs.items() if k != "shares"})


def tune(tasks, variants: dict[str, dict], rows, seeds: int, progress=None) -> dict:
    from teachbot.bench import misheard as M
    from teachbot.bench.dialogue import DATA, count_responses

    structures = {t: json.loads((DATA / f"{t}.json").read_text(encoding="utf-8")) for t in tasks}
    out: dict = {"seeds": [0, seeds - 1], "variants": variants, "tasks": {}}
    for task, structure in structures.items():
        typed = {"always": count_responses(structure, "always")["responses"]}
        typed_adaptive = count_responses(structure, "adaptive")["responses"]
        policies = {"always": "always"}
        for name, kwargs in variants.items():
            policies[name] = partial(variant_policy, kwargs)
            typed[name] = typed_adaptive
        out["tasks"][task] = {"typed": typed}
        for row in rows:
            rate, miss, questions = ROWS[row]
            block = M.measure_block({task: structure}, {task: typed}, seeds=seeds, first_seed=0,
                                    error_rates=(rate,) if rate else (), miss_rates=(miss,), clean=not rate,
                                    policies=policies, progress=progress)
            key = M.row_key(rate, miss, questions)
            cells = {name: block["tasks"][task][name][key] for name in policies}
            out["tasks"][task][row] = {
                name: {"responses": c["responses"], "x_typed": c["responses_over_clean"],
                       "right": c["trees_exactly_right"], "stored_errors": c["stored_errors"],
                       "vs_always": block["paired"][task][key].get(name)} for name, c in cells.items()}
            if progress:
                for name, c in out["tasks"][task][row].items():
                    progress(f"tune {task} {row} {name}: {c['responses']:.1f} ({c['x_typed']:.2f} x typed), "
                             f"{100 * c['right']:.0f} % right, {c['stored_errors']} stored")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m teachbot.bench.misheard_tune", description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=40, help="tuning seeds 0 .. N-1")
    parser.add_argument("--task", action="append", choices=("lay_out_table", "pour_liquid"))
    parser.add_argument("--variant", action="append", choices=sorted(VARIANT_SPECS))
    parser.add_argument("--rows", default="10_0,10_10", help=f"comma-separated of {', '.join(ROWS)}")
    args = parser.parse_args(argv)
    variants = {v: variant(v) for v in (args.variant or VARIANT_SPECS)}
    print(f"variants: {variants}", file=sys.stderr, flush=True)
    result = tune(args.task or ["pour_liquid", "lay_out_table"], variants, args.rows.split(","), args.seeds,
                  progress=lambda m: print(m, file=sys.stderr, flush=True))
    sys.stdout.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
