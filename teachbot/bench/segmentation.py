"""`teachbot bench segmentation`: the learner against baselines, on two sources of demonstrations.

Sources, reported separately:

* ``generated``: ``synthetic_demo`` — this project's own human-like teacher, with a
  ground truth read by the brief's contract from the motion it generated;
* ``teleoperated``: ``teachbot.bench.teleoperated_demo`` — a scripted operator driving
  the simulated arm through the real teleoperation path, ground truth from physics,
  written independently of the learner. When that module is not installed the source
  reports ``{"available": false}`` (and says so on stderr).

Structures (generated source): the bundled task structures of ``data/tasks`` (Lay out
Table, its training-video version, Pour Liquid), two pick-and-places of five primitives
each (10), the reference subjects' "make table" of Fig 6-16 with a third object (11), a
"set the table" with other verbs (12) and four pick-and-places (20); the thesis'
demonstration and test setups, vocal-cue rates 0 to 1. Subtask names get their slots
from the grammar (``teachbot.tasks.slots_from_name``); names the grammar
refuses are listed under ``unparsed_names`` and reach the learner without slots.

Methods, each partitioning a demonstration into the introduced primitive subtasks:

* ``teachbot``: the learner (phases by the contract, vote-based segmentation, eq. 3-8 by
  the exact DP);
* ``msv_baseline``: MSV thresholding (eqs. 2-3/2-4), ζ = mean MSV; the m − 1 longest
  rest gaps, in time order, are the boundaries;
* ``ruptures_baseline``: ``ruptures`` binary segmentation (L2) on position, speed and
  gripper, asked for m − 1 change points;
* ``msv_gripper_baseline``, ``ruptures_gripper_baseline``: the same detectors given what
  the learner is given besides names and cues — the number of primitives and the
  gripper events: the boundaries are chosen among the detector's candidates (2m of
  them, strongest first) and the gripper instants so that every primitive with a hand
  action contains its own (in order), preferring the strongest candidates;
* ``naive_baseline``: primitives with hand actions end at their gripper event, the
  others share the time between evenly.

Held-out protocol: each source has a development set of seeds, on which alone learner
parameters are tuned (``--development`` runs only it), and a held-out set with the same
structures, scenes and cue rates but other seeds; the figures reported (top level,
``generated``, ``teleoperated``) are the held-out set's, the development set's are under
``development``, and ``protocol`` lists the seeds of each. ``--quick`` runs one demonstration per
structure of the first held-out batch.

Scoring (the contract): a sample is right if assigned to its true primitive or,
inside a transition zone (which includes the retreat after a release), to either
neighbour; a boundary's error is its distance to the nearest instant of its zone
(zero-width zones when the record has none). Success: the method claims it, every
hand action lies in its own subtask, and every subtask covers at least half of its
true span (its ends taken, inside their zones, nearest the method's boundaries: any instant
of a zone is a right boundary). Learning time is the learner's median on Lay out Table.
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
TARGETS = {"success_rate": 0.98, "accuracy": 0.95, "boundary_error_median_s": 0.3, "boundary_error_p90_s": 1.0,
           "learn_seconds_lay_out_table": 0.5}
CUE_RATES = (0.0, 0.25, 0.5, 0.75, 1.0)
METHODS = ("teachbot", "msv_baseline", "ruptures_baseline", "msv_gripper_baseline", "ruptures_gripper_baseline",
           "naive_baseline")
SUMMARY_KEYS = ("success_rate", "accuracy", "boundary_error_median_s", "boundary_error_p90_s",
                "learn_seconds_lay_out_table")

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


class _Names:
    """Slots from the grammar, remembering the names it refused."""

    def __init__(self) -> None:
        self.unparsed: set[str] = set()

    def __call__(self, name: str) -> Slots | None:
        from teachbot.tasks import slots_from_name

        slots = slots_from_name(name)
        if slots is None:
            self.unparsed.add(name)
        return slots


_NAMES = _Names()


def bundled_task(name: str) -> TaskStructure:
    return task_from_dict(json.loads((_TASKS / f"{name}.json").read_text(encoding="utf-8")), _NAMES)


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


def _prim(name: str, *hands: str) -> dict:
    return {"name": name, "hand_actions": list(hands)}


#: the reference subjects' names (Fig 6-16: "make table" = "put knife" and "put fork"), with a
#: third object laid out the long way; 11 primitives
MAKE_TABLE = {"format": "teachbot-task/1", "name": "make table", "children": [
    {"name": "put knife", "children": [_prim("pick up knife", "close"), _prim("put knife onto placemat", "open")]},
    {"name": "put fork", "children": [_prim("approach fork"), _prim("pick fork", "close"),
                                      _prim("move fork to placemat"), _prim("put fork onto placemat", "open")]},
    {"name": "put spoon", "children": [_prim("approach spoon"), _prim("grasp spoon", "close"),
                                       _prim("move up spoon"), _prim("move spoon down to placemat"),
                                       _prim("put spoon onto placemat", "open")]},
]}
#: other verbs of the contract's table (take, carry, set, grab, lift, bring, release); 12 primitives
SET_THE_TABLE = {"format": "teachbot-task/1", "name": "set the table", "children": [
    {"name": "lay out knife", "children": [_prim("take knife", "close"), _prim("carry knife to placemat"),
                                           _prim("set knife on placemat", "open")]},
    {"name": "lay out fork", "children": [_prim("approach fork"), _prim("grab fork", "close"), _prim("lift fork"),
                                          _prim("bring fork to placemat"), _prim("release fork onto placemat", "open")]},
    {"name": "lay out spatula", "children": [_prim("approach spatula"), _prim("grasp spatula", "close"),
                                             _prim("move spatula down to placemat"),
                                             _prim("place spatula onto placemat", "open")]},
]}


def datasets(per_set: int):
    """(label, task, scene names, demonstrations) of the generated source."""
    demo_lot = ["lay_out_table_demo"] + [f"lay_out_table_setup_{i}" for i in range(1, 11)]
    demo_pour = ["pour_liquid_demo"] + [f"pour_liquid_setup_{i}" for i in range(1, 11)]
    return [
        ("lay_out_table", bundled_task("lay_out_table"), demo_lot, per_set),
        ("lay_out_table_training_video", bundled_task("lay_out_table_training_video"), demo_lot, per_set),
        ("pour_liquid", bundled_task("pour_liquid"), demo_pour, per_set),
        ("structure_10", layout_structure(["knife", "fork"]), ["workcell"], per_set),
        ("make_table_11", task_from_dict(MAKE_TABLE, _NAMES), ["workcell"], per_set),
        ("set_the_table_12", task_from_dict(SET_THE_TABLE, _NAMES), ["workcell"], per_set),
        ("structure_20", layout_structure(["knife", "fork", "spoon", "spatula"]), ["workcell"],
         max(1, per_set // 2)),
    ]


# --------------------------------------------------------------------------- baselines


def _filtered_msv(demo: Demonstration, params: LearningParameters) -> np.ndarray:
    w = window_samples(params.filter_window_s, demo.rate_hz)
    return msv(demo.t, average_positions(demo.positions, w), average_quaternions(demo.quaternions, w), params.eta)


def msv_rest_gaps(demo: Demonstration, params: LearningParameters) -> list[tuple[float, float]]:
    """Eqs. 2-3/2-4: an episode begins where MSV rises above ζ and ends where it falls to ζ
    (ζ = mean MSV, Lieberman's automatic choice). Returns the rest gaps between episodes as
    (length s, middle s), longest first."""
    m_sv = _filtered_msv(demo, params)
    zeta = float(np.mean(m_sv))
    above = m_sv > zeta
    begins = np.flatnonzero(above[1:] & ~above[:-1]) + 1  # eq. 2-3
    ends = np.flatnonzero(~above[1:] & above[:-1]) + 1  # eq. 2-4
    gaps = []
    for e in ends:
        nxt = begins[begins > e]
        if len(nxt):
            gaps.append((float(demo.t[nxt[0]] - demo.t[e]), float(0.5 * (demo.t[e] + demo.t[nxt[0]]))))
    return sorted(gaps, reverse=True)


def msv_threshold_boundaries(demo: Demonstration, m: int, params: LearningParameters) -> list[float]:
    """The m − 1 longest rest gaps of eqs. 2-3/2-4 (their middles), in time order."""
    return sorted(g[1] for g in msv_rest_gaps(demo, params)[: m - 1])


def ruptures_change_points(demo: Demonstration, n_bkps: int, rate_hz: float = 10.0) -> list[float]:
    """Change points of (position, speed, gripper), standardised, at ``rate_hz``, strongest first
    (binary segmentation finds them in that order)."""
    import ruptures as rpt

    step = max(1, int(round(demo.rate_hz / rate_hz)))
    t = demo.t[::step]
    pos = demo.positions[::step]
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    signal = np.column_stack([pos, speed, demo.gripper[::step]]).astype(float)
    std = signal.std(axis=0)
    signal = (signal - signal.mean(axis=0)) / np.where(std > 0, std, 1.0)
    n_bkps = min(n_bkps, len(t) - 2)
    if n_bkps < 1:
        return []
    algo = rpt.Binseg(model="l2", min_size=2, jump=1).fit(signal)
    order: list[float] = []
    for k in range(1, n_bkps + 1):  # binary segmentation is greedy: each k adds one point
        for b in algo.predict(n_bkps=k)[:-1]:
            x = float(t[min(b, len(t) - 1)])
            if x not in order:
                order.append(x)
    return order


def ruptures_boundaries(demo: Demonstration, m: int, rate_hz: float = 10.0) -> list[float]:
    """m − 1 change points, in time order."""
    return sorted(ruptures_change_points(demo, m - 1, rate_hz)) if m >= 2 else []


def gripper_events(demo: Demonstration) -> list[tuple[float, str]]:
    """(time, "close"/"open") of every gripper change."""
    g = demo.gripper
    return [(float(demo.t[i + 1]), "close" if g[i + 1] == 1 else "open") for i in np.flatnonzero(np.diff(g) != 0)]


def _event_owners(task: TaskStructure, demo: Demonstration) -> list[tuple[int, float]]:
    """(primitive index, time) of the observed hand actions paired in order with the introduced ones."""
    want = [(j, h) for j, p in enumerate(task.primitives) for h in p.hand_actions]
    seen = gripper_events(demo)
    out, k = [], 0
    for t, kind in seen:
        while k < len(want) and want[k][1] != kind:
            k += 1
        if k == len(want):
            break
        out.append((want[k][0], t))
        k += 1
    return out


def with_gripper(demo: Demonstration, task: TaskStructure, candidates: list[float]) -> list[float]:
    """m − 1 boundaries among ``candidates`` (strongest first) and the gripper instants such that
    every primitive with a hand action contains its own; the strongest candidates are preferred
    (each is worth 1/(rank + 1); a gripper instant used as a boundary is worth nothing)."""
    m = len(task.primitives)
    if m < 2:
        return []
    owners = _event_owners(task, demo)
    lo = [-np.inf] * m  # boundary after primitive j must be ≥ its own last event
    hi = [np.inf] * m  # … and before the first event of j + 1
    for j, t in owners:
        lo[j] = max(lo[j], t)
        if j > 0:
            hi[j - 1] = min(hi[j - 1], t - 1e-9)
    pool: dict[float, float] = {}
    for rank, c in enumerate(candidates):
        pool.setdefault(float(c), 1.0 / (rank + 1))
    for _, t in owners:
        pool.setdefault(float(t), 0.0)
    times = np.array(sorted(pool))
    worth = np.array([pool[x] for x in times])
    end = float(demo.t[-1])
    inner = (times > float(demo.t[0])) & (times < end)
    times, worth = times[inner], worth[inner]
    n = len(times)
    neg = -np.inf
    best = np.full((m - 1, n), neg)  # best[j, k]: boundaries 0..j chosen, boundary j at candidate k
    arg = np.zeros((m - 1, n), dtype=int)
    for j in range(m - 1):
        ok = (times >= lo[j]) & (times <= hi[j])
        if j == 0:
            best[0] = np.where(ok, worth, neg)
            continue
        run, idx = neg, 0
        for k in range(n):
            if ok[k] and run > neg:
                best[j, k], arg[j, k] = run + worth[k], idx
            if best[j - 1, k] > run:
                run, idx = best[j - 1, k], k
    if not n or np.max(best[m - 2]) == neg:
        return naive_boundaries(demo, task)  # no feasible choice: the events alone
    k = int(np.argmax(best[m - 2]))
    out = [float(times[k])]
    for j in range(m - 2, 0, -1):
        k = int(arg[j, k])
        out.append(float(times[k]))
    return sorted(out)


def naive_boundaries(demo: Demonstration, task: TaskStructure) -> list[float]:
    """Primitives with hand actions end at their (last) gripper event; the others share evenly
    the time between the neighbouring fixed ends (the demonstration's ends at the outside)."""
    m = len(task.primitives)
    fixed: dict[int, float] = {}
    for j, t in _event_owners(task, demo):
        fixed[j] = t
    ends = [None] * m
    ends[-1] = float(demo.t[-1])
    for j, t in fixed.items():
        if j < m - 1:
            ends[j] = t
    prev_j, prev_t = -1, float(demo.t[0])
    for j in range(m):
        if ends[j] is None:
            continue
        gap = j - prev_j
        for k in range(prev_j + 1, j):
            ends[k] = prev_t + (ends[j] - prev_t) * (k - prev_j) / gap
        prev_j, prev_t = j, ends[j]
    return [float(e) for e in ends[:-1]]


# --------------------------------------------------------------------------- scoring


def _labels(ends: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(ends, times, side="left"), 0, len(ends) - 1)


def truth_zones(record: dict) -> list[tuple[float, float]]:
    """The allowed zone of every inner boundary, from ``ground_truth.zones`` (``{"after": i,
    "start", "end"}``, the zone of the boundary after primitive i); a boundary without a zone
    has the zero-width zone at its ``end``."""
    gt = record["ground_truth"]
    prims = gt["primitives"]
    zones = [(float(p["end"]), float(p["end"])) for p in prims[:-1]]
    for z in gt.get("zones") or []:
        i = int(z["after"])
        if 0 <= i < len(zones):
            a, b = float(z["start"]), float(z["end"])
            zones[i] = (min(a, b, zones[i][0]), max(a, b, zones[i][1]))
    return zones


def score_partition(record: dict, demo: Demonstration, boundaries: list[float], claimed: bool) -> dict:
    """Accuracy, boundary errors and success of a partition given by its m − 1 inner boundaries."""
    truth = record["ground_truth"]["primitives"]
    m = len(truth)
    true_ends = np.array([float(p["end"]) for p in truth])
    zones = truth_zones(record)
    inner = sorted(float(b) for b in boundaries)[: m - 1]
    while len(inner) < m - 1:
        inner.append(float(demo.t[-1]))
    pred_ends = np.array(inner + [float(demo.t[-1])])
    t = demo.t
    true_l = _labels(true_ends, t)
    pred_l = _labels(pred_ends, t)
    right = true_l == pred_l
    for i, (z0, z1) in enumerate(zones):
        inside = (t >= z0) & (t <= z1)
        right |= inside & ((pred_l == i) | (pred_l == i + 1))
    accuracy = float(np.mean(right))
    errors = [max(0.0, z0 - b, b - z1) for b, (z0, z1) in zip(pred_ends[:-1], zones)]
    hands_ok = True
    changes = np.flatnonzero(np.diff(demo.gripper) != 0) + 1
    for i in changes:
        tt = demo.t[i - 1]  # the last sample before the hand acted: it belongs to the acting subtask
        if _labels(true_ends, np.array([tt]))[0] != _labels(pred_ends, np.array([tt]))[0]:
            hands_ok = False
    # "half of its true span" by the contract: any instant of a boundary's zone is a right boundary,
    # so the true span a subtask is measured against ends where its zone is nearest the learned boundary
    near_ends = true_ends.copy()
    for i, (z0, z1) in enumerate(zones):
        near_ends[i] = min(max(pred_ends[i], z0), z1)
    starts_t = np.concatenate([[demo.t[0]], near_ends[:-1]])
    starts_p = np.concatenate([[demo.t[0]], pred_ends[:-1]])
    overlap = np.minimum(near_ends, pred_ends) - np.maximum(starts_t, starts_p)
    own_part = bool(np.all(overlap >= 0.5 * (near_ends - starts_t) - 1e-9))
    return {"accuracy": accuracy, "errors": errors, "success": bool(claimed and hands_ok and own_part)}


def _summary(rows: list[dict], seconds: list[tuple[float, float]]) -> dict:
    """Figures of one method on one set; ``seconds`` (wall, CPU) of its Lay out Table runs. The
    learning time is wall-clock (on a shared machine it grows with the load); its CPU time is
    given beside it."""
    errors = [e for r in rows for e in r["errors"]]
    return {
        "success_rate": float(np.mean([r["success"] for r in rows])) if rows else 0.0,
        "accuracy": float(np.mean([r["accuracy"] for r in rows])) if rows else 0.0,
        "boundary_error_median_s": float(np.median(errors)) if errors else 0.0,
        "boundary_error_p90_s": float(np.percentile(errors, 90)) if errors else 0.0,
        "learn_seconds_lay_out_table": float(np.median([w for w, _ in seconds])) if seconds else 0.0,
        "learn_cpu_seconds_lay_out_table": float(np.median([c for _, c in seconds])) if seconds else 0.0,
        "demonstrations": len(rows),
    }


def run_methods(record: dict, task: TaskStructure, learner: Learner, params: LearningParameters) -> dict:
    """Every method's scored partition of one record, and the seconds each took: {method: (row, s)}."""
    demo = demonstration_from_dict(record)
    m = len(task.primitives)
    out = {}

    def timed(fn):
        w0, c0 = time.perf_counter(), time.process_time()
        value = fn()
        return value, (time.perf_counter() - w0, time.process_time() - c0)

    result, secs = timed(lambda: learner.learn(demo, task))
    out["teachbot"] = (score_partition(record, demo, [s.end for s in result.spans[:-1]], result.success), secs)
    gaps, secs = timed(lambda: msv_rest_gaps(demo, params))
    msv_b = sorted(g[1] for g in gaps[: m - 1])
    out["msv_baseline"] = (score_partition(record, demo, msv_b, True), secs)
    msv_g, secs = timed(lambda: with_gripper(demo, task, [g[1] for g in gaps[: 2 * m]]))
    out["msv_gripper_baseline"] = (score_partition(record, demo, msv_g, True), secs)
    order, secs = timed(lambda: ruptures_change_points(demo, 2 * m))  # greedy: the first m − 1 answer m − 1
    out["ruptures_baseline"] = (score_partition(record, demo, sorted(order[: m - 1]), True), secs)
    rpt_g, secs = timed(lambda: with_gripper(demo, task, order))
    out["ruptures_gripper_baseline"] = (score_partition(record, demo, rpt_g, True), secs)
    naive, secs = timed(lambda: naive_boundaries(demo, task))
    out["naive_baseline"] = (score_partition(record, demo, naive, True), secs)
    return out


class _RecordingFailed(Exception):
    """A demonstration the source could not record (the teleoperated operator failed physically)."""


def _measure_source(name: str, items, learner: Learner, params: LearningParameters) -> dict:
    """Run every method on (label, task, record-maker) items; per-method summaries and per-task rows."""
    rows = {k: [] for k in METHODS}
    seconds = {k: [] for k in METHODS}
    per_task: dict[str, list[dict]] = {}
    covered: dict[str, dict] = {}
    unrecorded: list[dict] = []
    for label, task, make, info in items:
        try:
            record = make()
        except _RecordingFailed as exc:  # the scripted operator failed physically: no demonstration
            _log(f"{name} {label} {info}: not recorded ({exc})")
            unrecorded.append({"label": label, **info, "why": str(exc)})
            continue
        got = run_methods(record, task, learner, params)
        for k, (row, secs) in got.items():
            rows[k].append(row)
            if label == "lay_out_table":
                seconds[k].append(secs)
        per_task.setdefault(label, []).append(got["teachbot"][0])
        entry = covered.setdefault(label, {"primitives": len(task.primitives), "demonstrations": []})
        entry["demonstrations"].append(info)
        row = got["teachbot"][0]
        _log(f"{name} {label} {info}: teachbot {'ok' if row['success'] else 'FAIL'} accuracy {row['accuracy']:.3f} "
             f"({got['teachbot'][1][0]:.2f} s); naive {got['naive_baseline'][0]['accuracy']:.3f}")
    out = {k: _summary(rows[k], seconds[k]) for k in METHODS}
    out["teachbot"]["per_task"] = {label: {k: v for k, v in _summary(r, []).items()
                                           if not k.startswith("learn_")} for label, r in per_task.items()}
    return {"methods": out, "covered": covered, "unrecorded": unrecorded}


#: the held-out protocol: every learner parameter is tuned on the development seeds only; the
#: figures reported (top level, ``generated``, ``teleoperated``) are the held-out seeds'
#: (the development set of the generated source has nine batches: the second and the third were
#: added when the batches before proved too small to tune the fine-phase rule on, the fourth and
#: the fifth when the rule tuned on three missed far more fine onsets on a fresh batch than on them,
#: the sixth and the seventh when the five were nearly solved while the held-out set lagged). The first
#: held-out batch (100000…) was read once, at stop 26 (2026-12-24: 94.2 % success, p90 1.10 s), the second
#: (800000…) once at stop 27 (2026-12-24: 100 % success, p90 1.11 s); each was then studied, so each is a
#: development batch (the eighth and the ninth). One batch of 52 moves the p90 by chance as much as a rule does
#: (0.46-1.03 s from one development batch to another), so the held-out set is now three fresh batches (156
#: demonstrations: 900000…, 1100000…, 1200000…), declared before anything was run on them (read once at
#: stop 28, 2026-12-24: 98.7 % success, p90 0.71 s; by batch 0.69, 0.64, 0.92 s; their errors have not been
#: looked at: whoever studies them makes them development batches and declares fresh held-out ones)
GENERATED_SEED0 = {"development": (1000, 200000, 300000, 400000, 500000, 600000, 700000, 100000, 800000),
                   "held_out": (900000, 1100000, 1200000)}
TELEOPERATED_SEED0 = {"development": 100, "held_out": 600}


def generated_set(per_set: int, seeds0) -> list:
    """The generated items of every batch whose first seeds are ``seeds0``."""
    return [item for seed0 in seeds0 for item in generated_items(per_set, seed0)]


def generated_items(per_set: int, seed0: int = 1000):
    from teachbot.bench.synthetic_demo import generate
    from teachbot.hardware.scene import load_scene

    items = []
    for d_index, (label, task, scenes, count) in enumerate(datasets(per_set)):
        for k in range(count):
            seed = seed0 + 1000 * d_index + k
            scene_name = scenes[k % len(scenes)]
            cue_rate = CUE_RATES[k % len(CUE_RATES)]

            def make(task=task, scene_name=scene_name, seed=seed, cue_rate=cue_rate):
                return generate(task, load_scene(scene_name), seed, cue_rate=cue_rate, human_quirks=True)

            items.append((label, task, make, {"scene": scene_name, "seed": seed, "cue_rate": cue_rate}))
    return items


def _source_digest() -> str:
    """A digest of the code a teleoperated recording depends on (the operator, the simulator, the
    scenes): a cached recording is reused only while that code is unchanged."""
    import hashlib

    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha1()
    for folder in (root / "bench" / "teleoperated", root / "hardware", root / "data"):
        for f in sorted(folder.rglob("*")):
            if f.is_file() and f.suffix in (".py", ".json", ".urdf", ".obj"):
                h.update(f.relative_to(root).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _cached(make, cache: Path | None, key: dict):
    """``make()``, or the record cached under ``cache`` for the same ``key`` (and source digest)."""
    if cache is None:
        return make
    import hashlib

    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    def cached():
        path = cache / f"teleoperated-{key['seed']}-{digest}.json"
        if path.is_file():
            try:
                return json.loads(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                pass  # a damaged cache entry is recorded again
        record = make()
        cache.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(record), encoding="utf-8")
        tmp.replace(path)
        return record

    return cached


def teleoperated_items(quick: bool, seed0: int = 100, cache: Path | None = None):
    """The independent source's items, or None when ``teachbot.bench.teleoperated_demo`` is absent.
    With ``cache`` (a folder) the recordings are kept there and reused while the recording code
    is unchanged."""
    try:
        from teachbot.bench.teleoperated_demo import DemonstrationFailed, record_teleoperated, teleoperated_corpus
    except ImportError as exc:
        _log(f"teleoperated source not available ({exc}); reporting it as unavailable")
        return None
    source = _source_digest() if cache is not None else None
    items = []
    for label, structure, scene_name, seed in teleoperated_corpus(quick, seed0):
        task = task_from_dict(structure, _NAMES, f"teleoperated corpus '{label}'")

        def make(structure=structure, scene_name=scene_name, seed=seed):
            try:
                return record_teleoperated(structure, scene_name, seed)
            except DemonstrationFailed as exc:
                raise _RecordingFailed(str(exc)) from exc

        key = {"structure": structure, "scene": scene_name, "seed": seed, "source": source}
        items.append((label.split("@")[0], task, _cached(make, cache, key), {"scene": scene_name, "seed": seed}))
    return items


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


def _split(name: str, gen_items, tele_items, learner: Learner, params: LearningParameters) -> dict:
    _log(f"--- {name} set")
    generated = _measure_source("generated", gen_items, learner, params)
    teleoperated = _measure_source("teleoperated", tele_items, learner, params) if tele_items else None
    return {"generated": generated, "teleoperated": teleoperated}


def _seeds(items) -> list[int]:
    return [int(info["seed"]) for _, _, _, info in items or []]


def measure(args=None, per_set: int = 8, seed0: int | None = None) -> dict:
    """Run the benchmark; progress goes to stderr. ``args.quick``: one demonstration per structure
    of the first held-out batch only; ``args.development``: the development set only (for tuning);
    ``args.cache``: a folder keeping the teleoperated recordings.

    The figures of ``generated`` and ``teleoperated`` (and the top-level ones) are the held-out
    set's; ``development`` holds the development set's, on which alone parameters are tuned."""
    quick = bool(getattr(args, "quick", False))
    dev_only = bool(getattr(args, "development", False))
    cache = getattr(args, "cache", None)
    cache = Path(cache) if cache else None
    if quick:
        per_set = 1
    params = LearningParameters()
    learner = Learner(params, generalize=True)
    gen_seed0 = dict(GENERATED_SEED0)
    if seed0 is not None:
        gen_seed0["held_out"] = (seed0,)
    elif quick:  # one demonstration per structure of the first held-out batch
        gen_seed0["held_out"] = gen_seed0["held_out"][:1]
    plan = {"held_out": None, "development": None}
    if not dev_only:
        plan["held_out"] = (generated_set(per_set, gen_seed0["held_out"]),
                            teleoperated_items(quick, TELEOPERATED_SEED0["held_out"], cache))
    if not quick or dev_only:
        plan["development"] = (generated_set(per_set, gen_seed0["development"]),
                               teleoperated_items(quick, TELEOPERATED_SEED0["development"], cache))
    # the first call pays for imports
    warm = generated_items(1, 1)[0]
    from teachbot.learning.demonstration import demonstration_from_dict as _d

    learner.learn(_d(warm[2]()), warm[1])
    splits = {name: _split(name, *items, learner, params) for name, items in plan.items() if items is not None}
    main = splits["held_out"] if "held_out" in splits else splits["development"]

    def block(split: dict, k: str) -> dict:
        g = split["generated"]["methods"][k]
        out = {key: g[key] for key in SUMMARY_KEYS}
        out["generated"] = dict(g)
        out["teleoperated"] = (dict(split["teleoperated"]["methods"][k]) if split["teleoperated"]
                               else {"available": False})
        return out

    out: dict = {}
    for k in METHODS:
        out[k] = block(main, k)
    out["teachbot"]["per_task"] = main["generated"]["methods"]["teachbot"]["per_task"]
    if main["teleoperated"]:
        out["teachbot"]["teleoperated"]["per_task"] = main["teleoperated"]["methods"]["teachbot"]["per_task"]
    out["development"] = ({k: block(splits["development"], k) for k in METHODS} if "development" in splits
                          else {"run": False})
    if "development" in splits and splits["development"]["teleoperated"]:
        dev = splits["development"]
        out["development"]["teachbot"]["per_task"] = dev["generated"]["methods"]["teachbot"]["per_task"]
        out["development"]["teachbot"]["teleoperated"]["per_task"] = \
            dev["teleoperated"]["methods"]["teachbot"]["per_task"]
    out["protocol"] = {
        "reported": "held_out" if "held_out" in splits else "development",
        "note": "learner parameters are tuned on the development seeds only; the top-level, 'generated' and "
                "'teleoperated' figures are the held-out seeds' ('development' holds the development seeds')",
        **{name: {"generated_seeds": _seeds(items[0]), "teleoperated_seeds": _seeds(items[1])}
           for name, items in plan.items() if items is not None},
    }
    gen_items = plan["held_out"][0] if plan["held_out"] else plan["development"][0]
    tele_items = plan["held_out"][1] if plan["held_out"] else plan["development"][1]
    out["demonstrations"] = len(gen_items)
    out["sources"] = {"generated": {"demonstrations": len(gen_items), "structures": main["generated"]["covered"]},
                      "teleoperated": ({"demonstrations": len(tele_items) - len(main["teleoperated"]["unrecorded"]),
                                        "structures": main["teleoperated"]["covered"],
                                        "unrecorded": main["teleoperated"]["unrecorded"]}
                                       if main["teleoperated"] else {"available": False})}
    out["unparsed_names"] = sorted(_NAMES.unparsed)
    if not quick:
        _log("timing the optimizers …")
        out["optimizer_timing"] = optimizer_timing()
    else:
        out["optimizer_timing"] = optimizer_timing(sizes=(7,))
    out["reference"] = REFERENCE
    out["targets"] = TARGETS
    return out


def _table(split: str, source: str, figures: dict, protocol: dict) -> list[str]:
    r0 = figures["teachbot"][source]
    if r0.get("available") is False:
        return [f"{source}: not available (teachbot.bench.teleoperated_demo is not installed)", ""]
    seeds = protocol.get(split, {}).get(f"{source}_seeds", [])
    seed_text = f", seeds {min(seeds)}–{max(seeds)}" if seeds else ""
    lines = [f"{source}, {split.replace('_', '-')} set: {r0.get('demonstrations', '?')} demonstrations{seed_text}",
             f"{'method':28s} {'success':>8s} {'accuracy':>9s} {'median err':>11s} {'p90 err':>9s} {'time LoT':>9s} "
             f"{'(CPU)':>8s}"]
    for name in METHODS:
        r = figures[name][source]
        lines.append(f"{name:28s} {r['success_rate']:8.1%} {r['accuracy']:9.1%} "
                     f"{r['boundary_error_median_s']:10.2f}s {r['boundary_error_p90_s']:8.2f}s "
                     f"{r['learn_seconds_lay_out_table']:8.3f}s {r.get('learn_cpu_seconds_lay_out_table', 0.0):7.3f}s")
    return lines + [""]


def report(result: dict) -> str:
    lines = []
    protocol = result.get("protocol", {})
    tables = [(protocol.get("reported", "held_out"), result)]
    if isinstance(result.get("development"), dict) and "teachbot" in result["development"] \
            and protocol.get("reported") != "development":
        tables.append(("development", result["development"]))
    for split, figures in tables:
        for source in ("generated", "teleoperated"):
            lines += _table(split, source, figures, protocol)
    t = result["teachbot"]
    lines.append(f"targets: success ≥ 98 %, accuracy ≥ 95 %, median boundary error ≤ 0.3 s, p90 ≤ 1.0 s, "
                 f"learning ≤ 0.5 s for Lay out Table (reference: {REFERENCE['learning']}; "
                 f"{REFERENCE['success']})")
    lines.append("success = claimed, hand actions in their subtasks, each subtask ≥ half its true span; a sample "
                 "in a transition zone may go to either neighbour; boundary error = distance to the zone")
    for label, r in t.get("per_task", {}).items():
        lines.append(f"  {label:30s} success {r['success_rate']:.0%}, accuracy {r['accuracy']:.1%}, "
                     f"median error {r['boundary_error_median_s']:.2f} s, p90 {r['boundary_error_p90_s']:.2f} s")
    if result.get("unparsed_names"):
        lines.append("names the grammar refused (learned without slots): " + ", ".join(result["unparsed_names"]))
    lines.append("")
    lines.append("optimizer timing (same J; coarse-to-fine = Table 3-1, dynamic program = exact):")
    for row in result.get("optimizer_timing", []):
        c2f = f"{row['coarse_to_fine_s'] * 1000:.1f} ms" if row["coarse_to_fine_s"] is not None else "too large"
        lines.append(f"  {row['primitives']:3d} primitives, {row['episodes']:3d} episodes: "
                     f"DP {row['dynamic_program_s'] * 1000:.1f} ms, coarse-to-fine {c2f}, "
                     f"same optimum: {'yes' if row['same_optimum'] else 'no'}")
    return "\n".join(lines)
