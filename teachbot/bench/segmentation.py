"""`teachbot bench segmentation`: the learner against two baselines on synthetic demonstrations.

Data: generated demonstrations (``synthetic_demo``) of Lay out Table, Pour Liquid
and structures of 10 and 20 primitive subtasks, with vocal-cue rates from 0 to 1,
in the thesis' demonstration and test setups. Each method partitions every
demonstration into the introduced primitive subtasks:

* ``teachbot``: the learner (vote-based segmentation, eq. 3-8 assignment, exact DP,
  then the boundary refinement among sub-threshold candidates);
* ``msv_baseline``: MSV thresholding (eqs. 2-3/2-4) with ζ = mean MSV; the motion
  episodes' rest gaps, longest first, become the m − 1 subtask boundaries in order;
* ``ruptures_baseline``: a change-point detector (``ruptures`` binary segmentation,
  L2 cost) on position, speed and gripper, asked for m − 1 change points, in order.

Measures per method: automatic success rate (the method claims success, every hand
action lies in the subtask it was introduced for, and every subtask covers at least
half of its true span — "partitioned as expected"),
per-sample assignment accuracy, boundary error (median, p90) and, for teachbot,
learning time for Lay out Table. Also the time of the coarse-to-fine search and of
the exact dynamic program for 7 to 50 primitives.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from teachbot.learning.demonstration import Demonstration, demonstration_from_dict
from teachbot.learning.learner import Learner
from teachbot.learning.motion import average_positions, average_quaternions, msv, window_samples
from teachbot.learning.objective import AssignmentProblem
from teachbot.learning.optimizers import coarse_to_fine, dynamic_program
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.task import Slots, TaskNode, TaskStructure, task_from_dict, task_from_tree

REFERENCE = {
    "success": "1 automatic failure in the user study (Subject 5, Lay out Table, §6.3)",
    "learning": "learning stage 0.05–0.58 min (Tables 6-2, 6-3)",
}
TARGETS = {"success_rate": 0.95, "accuracy": 0.95, "boundary_error_median_s": 0.3, "learn_seconds_lay_out_table": 0.5}
CUE_RATES = (0.0, 0.25, 0.5, 0.75, 1.0)

_TASKS = Path(__file__).resolve().parent.parent / "data" / "tasks"
_SLOTS = {
    "approach": lambda o, t: Slots("approach", None, None, o),
    "grasp": lambda o, t: Slots("grasp", None, None, o),
    "move up": lambda o, t: Slots("move", "up", None, o),
    "move down to": lambda o, t: Slots("move", "down to", None, o, None, t),
    "place onto": lambda o, t: Slots("place", "onto", None, o, None, t),
}


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _slots_of(name: str) -> Slots | None:
    from teachbot.commands.learn import slots_from_name

    return slots_from_name(name)


def bundled_task(name: str) -> TaskStructure:
    return task_from_dict(json.loads((_TASKS / f"{name}.json").read_text(encoding="utf-8")), _slots_of)


def layout_structure(objects: list[str], target: str = "placemat") -> TaskStructure:
    """Five primitives per object (approach, grasp, move up, move down to, place onto)."""
    children = []
    for obj in objects:
        prims = [
            TaskNode(f"approach {obj}", hand_actions=(), primitive=True, slots=_SLOTS["approach"](obj, target)),
            TaskNode(f"grasp {obj}", hand_actions=("close",), primitive=True, slots=_SLOTS["grasp"](obj, target)),
            TaskNode(f"move up {obj}", hand_actions=(), primitive=True, slots=_SLOTS["move up"](obj, target)),
            TaskNode(f"move {obj} down to {target}", hand_actions=(), primitive=True,
                     slots=_SLOTS["move down to"](obj, target)),
            TaskNode(f"place {obj} onto {target}", hand_actions=("open",), primitive=True,
                     slots=_SLOTS["place onto"](obj, target)),
        ]
        children.append(TaskNode(f"lay out {obj}", children=prims))
    return task_from_tree(TaskNode("lay out " + " and ".join(objects), children=children))


def datasets(per_set: int):
    """(label, task, scene names) of the benchmark."""
    return [
        ("lay_out_table", bundled_task("lay_out_table"),
         ["lay_out_table_demo"] + [f"lay_out_table_setup_{i}" for i in range(1, 11)]),
        ("pour_liquid", bundled_task("pour_liquid"),
         ["pour_liquid_demo"] + [f"pour_liquid_setup_{i}" for i in range(1, 11)]),
        ("structure_10", layout_structure(["knife", "fork"]), ["workcell"]),
        ("structure_20", layout_structure(["knife", "fork", "spoon", "spatula"]), ["workcell"]),
    ]


# --------------------------------------------------------------------------- baselines


def _filtered_msv(demo: Demonstration, params: LearningParameters) -> np.ndarray:
    w = window_samples(params.filter_window_s, demo.rate_hz)
    return msv(demo.t, average_positions(demo.positions, w), average_quaternions(demo.quaternions, w), params.eta)


def msv_threshold_boundaries(demo: Demonstration, m: int, params: LearningParameters) -> list[float]:
    """Eqs. 2-3/2-4: an episode begins where MSV rises above ζ and ends where it falls to ζ
    (ζ = mean MSV, Lieberman's automatic choice). The rest gaps between episodes, the
    longest m − 1 of them, give the subtask boundaries (their middles) in time order."""
    m_sv = _filtered_msv(demo, params)
    zeta = float(np.mean(m_sv))
    above = m_sv > zeta
    begins = np.flatnonzero(above[1:] & ~above[:-1]) + 1  # eq. 2-3
    ends = np.flatnonzero(~above[1:] & above[:-1]) + 1  # eq. 2-4
    gaps = []
    for e in ends:
        nxt = begins[begins > e]
        if len(nxt):
            gaps.append((demo.t[nxt[0]] - demo.t[e], 0.5 * (demo.t[e] + demo.t[nxt[0]])))
    chosen = sorted(g[1] for g in sorted(gaps, reverse=True)[: m - 1])
    return chosen


def ruptures_boundaries(demo: Demonstration, m: int, rate_hz: float = 10.0) -> list[float]:
    """Change points of (position, speed, gripper), standardised, at ``rate_hz``."""
    import ruptures as rpt

    step = max(1, int(round(demo.rate_hz / rate_hz)))
    t = demo.t[::step]
    pos = demo.positions[::step]
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    signal = np.column_stack([pos, speed, demo.gripper[::step]]).astype(float)
    std = signal.std(axis=0)
    signal = (signal - signal.mean(axis=0)) / np.where(std > 0, std, 1.0)
    if m < 2:
        return []
    n_bkps = min(m - 1, len(t) - 2)
    bkps = rpt.Binseg(model="l2", min_size=2, jump=1).fit(signal).predict(n_bkps=n_bkps)
    return [float(t[min(b, len(t) - 1)]) for b in bkps[:-1]]


# --------------------------------------------------------------------------- scoring


def _labels(ends: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(ends, times, side="left"), 0, len(ends) - 1)


def score_partition(record: dict, demo: Demonstration, boundaries: list[float], claimed: bool) -> dict:
    """Accuracy, boundary errors and success of a partition given by its m − 1 inner boundaries."""
    truth = record["ground_truth"]["primitives"]
    m = len(truth)
    true_ends = np.array([p["end"] for p in truth])
    inner = sorted(boundaries)[: m - 1]
    while len(inner) < m - 1:
        inner.append(float(demo.t[-1]))
    pred_ends = np.array(inner + [float(demo.t[-1])])
    accuracy = float(np.mean(_labels(true_ends, demo.t) == _labels(pred_ends, demo.t)))
    errors = [abs(a - b) for a, b in zip(pred_ends[:-1], true_ends[:-1])]
    hands_ok = True
    changes = np.flatnonzero(np.diff(demo.gripper) != 0) + 1
    for i in changes:
        tt = demo.t[i - 1]  # the last sample before the hand acted: it belongs to the acting subtask
        if _labels(true_ends, np.array([tt]))[0] != _labels(pred_ends, np.array([tt]))[0]:
            hands_ok = False
    starts_t = np.concatenate([[demo.t[0]], true_ends[:-1]])
    starts_p = np.concatenate([[demo.t[0]], pred_ends[:-1]])
    overlap = np.minimum(true_ends, pred_ends) - np.maximum(starts_t, starts_p)
    own_part = bool(np.all(overlap >= 0.5 * (true_ends - starts_t)))
    return {"accuracy": accuracy, "errors": errors, "success": bool(claimed and hands_ok and own_part)}


def _summary(rows: list[dict]) -> dict:
    errors = [e for r in rows for e in r["errors"]]
    return {
        "success_rate": float(np.mean([r["success"] for r in rows])) if rows else 0.0,
        "accuracy": float(np.mean([r["accuracy"] for r in rows])) if rows else 0.0,
        "boundary_error_median_s": float(np.median(errors)) if errors else 0.0,
        "boundary_error_p90_s": float(np.percentile(errors, 90)) if errors else 0.0,
    }


def optimizer_timing(sizes=(7, 10, 20, 50), episodes_per_primitive: int = 4, seed: int = 0) -> list[dict]:
    """Seconds of the coarse-to-fine search and of the dynamic program on pick-and-place shaped problems."""
    rng = np.random.default_rng(seed)
    out = []
    for m in sizes:
        required = [("close",) if j % 5 == 1 else ("open",) if j % 5 == 3 else () for j in range(m)]
        hands, truth = [], []
        for j in range(m):
            k = int(rng.integers(2, 2 * episodes_per_primitive - 1))
            for i in range(k):
                hands.append(required[j] if i == k - 1 else ())
                truth.append(j)
        n = len(hands)
        joint = rng.random((n, m)) * 0.5
        joint[np.arange(n), truth] += 0.5
        problem = AssignmentProblem(joint=joint, hands=hands, required=required,
                                    cue_after=(rng.random(n) < 0.2).astype(int), named=np.zeros((n, m), dtype=int))
        t0 = time.perf_counter()
        dp = dynamic_program(problem)
        t1 = time.perf_counter()
        try:
            c2f = coarse_to_fine(problem)
            t2 = time.perf_counter()
            c2f_s, same = t2 - t1, bool(abs(c2f.score - dp.score) < 1e-9)
        except Exception:  # a group too large for brute force
            c2f_s, same = None, False
        out.append({"primitives": m, "episodes": n, "dynamic_program_s": t1 - t0, "coarse_to_fine_s": c2f_s,
                    "same_optimum": same})
    return out


def measure(args=None, per_set: int = 12, seed0: int = 1000) -> dict:
    """Run the benchmark; progress goes to stderr."""
    from teachbot.bench.synthetic_demo import generate
    from teachbot.hardware.scene import load_scene

    params = LearningParameters()
    learner = Learner(params, generalize=True)
    rows = {"teachbot": [], "msv_baseline": [], "ruptures_baseline": []}
    per_task: dict[str, dict] = {}
    lay_out_seconds = []
    baseline_seconds: dict[str, list[float]] = {"msv_baseline": [], "ruptures_baseline": []}
    warm = False
    for d_index, (label, task, scenes) in enumerate(datasets(per_set)):
        task_rows = []
        for k in range(per_set):
            seed = seed0 + 1000 * d_index + k
            scene = load_scene(scenes[k % len(scenes)])
            cue_rate = CUE_RATES[k % len(CUE_RATES)]
            record = generate(task, scene, seed, cue_rate=cue_rate)
            demo = demonstration_from_dict(record)
            if not warm:
                learner.learn(demo, task)  # first call pays for imports
                warm = True
            result = learner.learn(demo, task)
            bounds = [s.end for s in result.spans[:-1]]
            row = score_partition(record, demo, bounds, result.success)
            rows["teachbot"].append(row)
            task_rows.append(row)
            if label == "lay_out_table":
                lay_out_seconds.append(result.seconds)
            m = len(task.primitives)
            t0 = time.perf_counter()
            msv_b = msv_threshold_boundaries(demo, m, params)
            t1 = time.perf_counter()
            rpt_b = ruptures_boundaries(demo, m)
            t2 = time.perf_counter()
            if label == "lay_out_table":
                baseline_seconds["msv_baseline"].append(t1 - t0)
                baseline_seconds["ruptures_baseline"].append(t2 - t1)
            rows["msv_baseline"].append(score_partition(record, demo, msv_b, True))
            rows["ruptures_baseline"].append(score_partition(record, demo, rpt_b, True))
            _log(f"{label} {k + 1}/{per_set}: teachbot {'ok' if row['success'] else 'FAIL'} "
                 f"accuracy {row['accuracy']:.3f}, {result.seconds:.2f} s (cues {cue_rate:.2f}, "
                 f"{record['rate_hz']:g} Hz)")
        per_task[label] = _summary(task_rows)
    out = {name: _summary(r) for name, r in rows.items()}
    lay = float(np.median(lay_out_seconds)) if lay_out_seconds else 0.0
    out["teachbot"]["learn_seconds_lay_out_table"] = lay
    for name, secs in baseline_seconds.items():
        out[name]["learn_seconds_lay_out_table"] = float(np.median(secs)) if secs else 0.0
    out["teachbot"]["per_task"] = per_task
    out["demonstrations"] = len(rows["teachbot"])
    _log("timing the optimizers …")
    out["optimizer_timing"] = optimizer_timing()
    out["reference"] = REFERENCE
    out["targets"] = TARGETS
    return out


def report(result: dict) -> str:
    t = result["teachbot"]
    lines = [f"Segmentation and assignment on {result.get('demonstrations', '?')} synthetic demonstrations",
             "(Lay out Table, Pour Liquid, 10 and 20 primitives; vocal-cue rates 0–1)", ""]
    head = f"{'method':20s} {'success':>8s} {'accuracy':>9s} {'median err':>11s} {'p90 err':>9s} {'time LoT':>9s}"
    lines.append(head)
    for name in ("teachbot", "msv_baseline", "ruptures_baseline"):
        r = result[name]
        lines.append(f"{name:20s} {r['success_rate']:8.1%} {r['accuracy']:9.1%} "
                     f"{r['boundary_error_median_s']:10.2f}s {r['boundary_error_p90_s']:8.2f}s "
                     f"{r['learn_seconds_lay_out_table']:8.3f}s")
    lines.append("")
    lines.append(f"success rate {t['success_rate']:.1%} (target ≥ 95 %; reference: {REFERENCE['success']}); "
                 "success = claimed, hand actions in their subtasks, each subtask ≥ half its true span")
    lines.append(f"accuracy {t['accuracy']:.1%} (target ≥ 95 %)")
    lines.append(f"median boundary error {t['boundary_error_median_s']:.2f} s (target ≤ 0.3 s)")
    lines.append(f"learning time, Lay out Table {t['learn_seconds_lay_out_table']:.2f} s "
                 f"(target ≤ 0.5 s; reference: {REFERENCE['learning']})")
    for label, r in t.get("per_task", {}).items():
        lines.append(f"  {label:14s} success {r['success_rate']:.0%}, accuracy {r['accuracy']:.1%}, "
                     f"median error {r['boundary_error_median_s']:.2f} s")
    lines.append("")
    lines.append("optimizer timing (same J; coarse-to-fine = Table 3-1, dynamic program = exact):")
    for row in result.get("optimizer_timing", []):
        c2f = f"{row['coarse_to_fine_s'] * 1000:.1f} ms" if row["coarse_to_fine_s"] is not None else "too large"
        lines.append(f"  {row['primitives']:3d} primitives, {row['episodes']:3d} episodes: "
                     f"DP {row['dynamic_program_s'] * 1000:.1f} ms, coarse-to-fine {c2f}, "
                     f"same optimum: {'yes' if row['same_optimum'] else 'no'}")
    return "\n".join(lines)
