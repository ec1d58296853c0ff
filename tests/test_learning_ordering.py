"""Any-order subtasks in the order the current setup favours (``teachbot.learning.ordering``)."""

import itertools
from dataclasses import fields

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adapting import adapt_result

from teachbot.execution.following import follow
from teachbot.learning.adaptation import AdaptationError, TaskPath, adapt
from teachbot.learning.learner import PrimitiveSpan
from teachbot.learning.ordering import (
    adapt_in_order,
    any_order_blocks,
    path_cost,
    shortest_order,
    slice_generalized,
)
from teachbot.learning.task import TaskNode, task_from_tree

KNIFE_MOVE = (np.array([0.04, -0.06, 0.0]), Rotation.from_euler("z", 25, degrees=True))
PLACEMAT_MOVE = (np.array([-0.05, 0.03, 0.0]), Rotation.from_euler("z", -15, degrees=True))
FORK_MOVE = (np.array([-0.03, -0.04, 0.0]), Rotation.from_euler("z", 10, degrees=True))


def moved(pose, move):
    t, r = move
    p = np.asarray(pose, dtype=float)
    return tuple(np.concatenate([r.apply(p[:3]) + t, (r * Rotation.from_quat(p[3:])).as_quat()]))


def quat_angle(a, b):
    return 2 * np.arccos(np.clip(np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=1)), 0, 1))


@pytest.fixture(scope="module")
def learned(learned_lay_out_table):
    return learned_lay_out_table


@pytest.fixture(scope="module")
def ctx(learned):
    """What adapt_in_order needs, for the demonstration setup."""
    g = learned.generalization
    names = [o.name for o in learned.demo.objects]
    samples = [e.index for e in learned.engagements if e.object_index is not None]
    objects = {o.name: tuple(o.pose) for o in learned.demo.objects}
    start = tuple(np.concatenate([g.positions[0], g.quaternions[0]]))
    blocks = any_order_blocks(learned.structure.relationships, learned.spans, learned.demo.t, learned.task)
    return {"g": g, "names": names, "samples": samples, "objects": objects, "start": start, "blocks": blocks[0]}


def run(ctx, objects, order, blocks=None, start=None, scheme="II"):
    return adapt_in_order(ctx["g"], objects, ctx["start"] if start is None else start,
                          ctx["blocks"] if blocks is None else blocks, order, names=ctx["names"],
                          scheme=scheme, engagement_samples=ctx["samples"])


def new_setup(ctx):
    objects = dict(ctx["objects"])
    objects["knife"] = moved(objects["knife"], KNIFE_MOVE)
    objects["placemat"] = moved(objects["placemat"], PLACEMAT_MOVE)
    objects["fork"] = moved(objects["fork"], FORK_MOVE)
    g = ctx["g"]
    start = tuple(np.concatenate([g.positions[0] + [0.03, 0.05, -0.02],
                                  (Rotation.from_euler("y", 10, degrees=True)
                                   * Rotation.from_quat(g.quaternions[0])).as_quat()]))
    return objects, start


def assert_same_path(a: TaskPath, b: TaskPath):
    for f in fields(TaskPath):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert np.array_equal(va, vb), f.name
        else:
            assert va == vb, f.name


# ---------------------------------------------------------------- blocks from the task structure

def test_blocks_of_lay_out_table_are_its_two_children(learned, ctx):
    assert learned.structure.relationships["lay out table"] == "any_order"
    n = len(learned.demo.t)
    (knife, fork), = any_order_blocks(learned.structure.relationships, learned.spans, learned.demo.t, learned.task)
    assert knife[0] == 0 and knife[1] == fork[0] and fork[1] == n
    hs = ctx["samples"]  # grasp knife, release on placemat, grasp fork, release on placemat
    assert knife[0] <= hs[0] < hs[1] < knife[1] <= hs[2] < hs[3] < fork[1]
    # the TaskKnowledge itself and the root node are accepted as well
    assert any_order_blocks(learned.structure, learned.spans, learned.demo.t, learned.task.root) == [[knife, fork]]


def test_blocks_follow_the_tree_in_preorder_and_convert_times_to_samples():
    def leaf(name):
        return TaskNode(name, primitive=True)

    inner = TaskNode("inner", [leaf("c"), leaf("d")])
    root = TaskNode("root", [TaskNode("left", [leaf("a"), leaf("b")]), TaskNode("right", [inner, leaf("e")])])
    task = task_from_tree(root)
    t = np.arange(101) * 0.1  # 0 .. 10 s
    edges = [0.0, 2.0, 3.0, 5.0, 7.0, 10.0]  # a | b | c | d | e
    spans = [PrimitiveSpan(p.name, a, b, None, None) for p, a, b in zip(task.primitives, edges, edges[1:])]
    rel = {"root": "any_order", "left": "sequential", "right": "any_order", "inner": "any_order"}
    blocks = any_order_blocks(rel, spans, t, task)
    # a span's end sample belongs to it: [0, 3.0 s] → samples [0, 31), (3.0, 10] → [31, 101)
    assert blocks == [[(0, 31), (31, 101)], [(31, 71), (71, 101)], [(31, 51), (51, 71)]]
    assert any_order_blocks({"root": "sequential"}, spans, t, task) == []
    # an empty child is left out; a node left with one child is skipped
    spans[4] = PrimitiveSpan("e", 10.0, 10.0, None, None)
    spans[3] = PrimitiveSpan("d", 5.0, 10.0, None, None)
    assert any_order_blocks({"right": "any_order"}, spans, t, task) == []


# ---------------------------------------------------------------- slicing

def test_whole_slice_adapts_exactly_like_gamma_w(learned, ctx):
    g = ctx["g"]
    objects, start = new_setup(ctx)
    whole = slice_generalized(g, 0, len(g.t), engagement_samples=ctx["samples"])
    assert len(whole.indices) == len(whole.object_frames) == len(whole.oriented_frames) == 4
    assert_same_path(adapt(whole, objects, start, names=ctx["names"]), adapt_result(learned, objects, start))


def test_slice_rebases_indices_frames_and_weights(ctx):
    g = ctx["g"]
    _, (a, b) = ctx["blocks"]
    s = slice_generalized(g, a, b, engagement_samples=ctx["samples"])
    assert len(s.t) == b - a and np.array_equal(s.t, g.t[a:b]) and np.array_equal(s.positions, g.positions[a:b])
    assert [ix.h + a for ix in s.indices] == ctx["samples"][2:]
    assert [f.engagement for f in s.object_frames] == [0, 1]
    assert s.indices[0].previous == 0 and 0 < s.indices[0].q < s.indices[0].b and s.indices[0].p < s.indices[0].b
    assert s.indices[1] == type(s.indices[1])(*(v - a for v in (g.indices[3].previous, g.indices[3].p,
                                                                 g.indices[3].q, g.indices[3].b, g.indices[3].h)))
    assert s.critical == [(bb - a, hh - a) for bb, hh in g.critical[2:]]
    assert [(d.start + a, d.end + a) for d in s.docking] == [(d.start, d.end) for d in g.docking[2:]]
    assert s.blending.lambda2[0] == 1.0 and s.blending.lambda1[0] == 0.0
    for bb, hh in s.critical:
        assert np.all(s.blending.lambda1[bb:hh + 1] == 1.0)
    # the object-oriented frame of its first engagement pivots on Γ_W's position at the start
    assert s.oriented_frames[0].frame[:3] == pytest.approx(tuple(g.positions[a]))
    back, _ = s.oriented_frames[0].to_world()
    assert back == pytest.approx(g.positions[a:b], abs=1e-12)
    # from Γ_W's own pose there, in the demonstration setup, adapt gives the slice back
    path = adapt(s, ctx["objects"], np.concatenate([g.positions[a], g.quaternions[a]]), names=ctx["names"])
    assert path.positions == pytest.approx(g.positions[a:b], abs=1e-9)
    assert path.engagements == [ix.h for ix in s.indices]
    with pytest.raises(AdaptationError):
        slice_generalized(g, 10, 5)


# ---------------------------------------------------------------- adapt_in_order

def test_taught_order_with_one_block_is_adapt(learned, ctx):
    objects, start = new_setup(ctx)
    n = len(ctx["g"].t)
    for scheme in ("I", "II"):
        path = run(ctx, objects, [0], blocks=[(0, n)], start=start, scheme=scheme)
        assert_same_path(path, adapt_result(learned, objects, start, scheme=scheme))
        assert np.array_equal(path.source, np.arange(n))


@pytest.mark.parametrize("blocks", [None, [(300, 2418), (2418, 4000)], [(300, 1391), (1391, 3000), (3000, 4000)]])
def test_taught_order_in_the_demonstration_setup_gives_gamma_w_back(ctx, blocks):
    g = ctx["g"]
    n = len(g.t)
    k = len(blocks) if blocks else 2
    path = run(ctx, ctx["objects"], list(range(k)), blocks=blocks)
    assert np.array_equal(path.source, np.arange(n))
    assert path.positions == pytest.approx(g.positions, abs=1e-9)
    assert quat_angle(path.quaternions, g.quaternions).max() < 1e-6
    assert path.t == pytest.approx(g.t, abs=1e-9)
    assert path.engagements == ctx["samples"]


@pytest.mark.parametrize("scheme", ["I", "II"])
def test_swapped_order_keeps_critical_episodes_on_their_objects(ctx, scheme):
    g = ctx["g"]
    objects, start = new_setup(ctx)
    path = run(ctx, objects, [1, 0], start=start, scheme=scheme)
    (ka, kb), (fa, fb) = ctx["blocks"]
    # every Γ_W sample once, the fork block first; a hold point after the final release
    assert np.array_equal(path.source[:-1], np.concatenate([np.arange(fa, fb), np.arange(ka, kb)]))
    assert path.source[-1] == path.source[-2] and path.n == len(g.t) + 1
    assert np.all(np.diff(path.t) > 0)
    src = path.source[1:]  # the taught spacing before every point (t[1] − t[0] before sample 0)
    spacing = np.where(src > 0, g.t[src] - g.t[np.maximum(src - 1, 0)], g.t[1] - g.t[0])
    assert np.diff(path.t) == pytest.approx(spacing, abs=1e-9) and path.t[0] == g.t[0]
    h = ctx["samples"]
    assert [int(path.source[i]) for i in path.engagements] == [h[2], h[3], h[0], h[1]]
    names = ctx["names"]
    for frame, d in zip(path.frames, (g.docking[2], g.docking[3], g.docking[0], g.docking[1])):
        assert frame[0] == pytest.approx(objects[names[d.object_index]], abs=1e-12)
    assert path.positions[0] == pytest.approx(np.asarray(start[:3]), abs=1e-12)
    moves = {"knife": KNIFE_MOVE, "placemat": PLACEMAT_MOVE, "fork": FORK_MOVE}
    for d in g.docking:  # λ1 = 1: each critical episode exactly where its object now is
        idx = np.flatnonzero((path.source >= d.start) & (path.source <= d.end))[: d.end - d.start + 1]
        assert list(path.source[idx]) == list(range(d.start, d.end + 1))
        assert np.all(path.lambda1[idx] == 1.0) and np.all(path.critical[idx])
        t, r = moves[names[d.object_index]]
        assert path.positions[idx] == pytest.approx(r.apply(g.positions[d.start:d.end + 1]) + t, abs=1e-9)
        expect = (r * Rotation.from_quat(g.quaternions[d.start:d.end + 1])).as_quat()
        assert quat_angle(path.quaternions[idx], expect).max() < 1e-6
    # segments count the engagements of the whole path
    assert list(path.segment[path.engagements]) == [0, 1, 2, 3] and path.segment[-1] == 4
    assert np.all(np.diff(path.segment) >= 0)


def test_swapped_path_is_continuous_and_followable(ctx):
    g = ctx["g"]
    objects, start = new_setup(ctx)
    path = run(ctx, objects, [1, 0], start=start)
    taught = np.linalg.norm(np.diff(g.positions, axis=0), axis=1).max()
    steps = np.linalg.norm(np.diff(path.positions, axis=0), axis=1)
    joins = np.flatnonzero(np.diff(path.source) != 1)  # the last point of each piece
    assert len(joins) == 2  # fork block → knife block, and the hold point at the end
    for j in joins:
        assert steps[j] <= taught + 1e-9  # each piece continues one taught step from the previous end
    assert quat_angle(path.quaternions[1:], path.quaternions[:-1]).max() < np.radians(2.0)
    # the knife block (from sample 0) is adapt's path from where the fork block ended
    (ka, kb), (fa, fb) = ctx["blocks"]
    cut = fb - fa
    end_of_fork = np.concatenate([path.positions[cut - 1], path.quaternions[cut - 1]])
    alone = adapt(ctx["g"], objects, end_of_fork, names=ctx["names"], engagement_samples=ctx["samples"])
    assert path.positions[cut:cut + kb - ka] == pytest.approx(alone.positions[ka:kb], abs=1e-12)
    out = follow(path)
    assert [h for h, _ in out.reached] == path.engagements
    assert out.positions[-1] == pytest.approx(path.positions[-1], abs=1e-6)
    followed = np.linalg.norm(np.diff(out.positions, axis=0), axis=1)
    assert followed.max() < 5e-3  # a few mm per control period, block join included


def test_prefix_and_suffix_stay_in_place(ctx):
    g = ctx["g"]
    objects, start = new_setup(ctx)
    blocks = [(300, 2418), (2418, 4000)]
    path = run(ctx, objects, [1, 0], blocks=blocks, start=start)
    assert np.array_equal(path.source, np.r_[0:300, 2418:4000, 300:2418, 4000:len(g.t)])
    assert path.positions[0] == pytest.approx(np.asarray(start[:3]), abs=1e-12)
    h = ctx["samples"]
    assert [int(path.source[i]) for i in path.engagements] == [h[2], h[0], h[1], h[3]]
    steps = np.linalg.norm(np.diff(path.positions, axis=0), axis=1)
    assert steps.max() < 2 * np.linalg.norm(np.diff(g.positions, axis=0), axis=1).max() + 1e-3
    # the prefix engages nothing: the taught motion carried to the robot's pose
    shift = np.asarray(start[:3]) - g.positions[0]
    assert path.positions[:300] == pytest.approx(g.positions[:300] + shift, abs=1e-12)
    assert [int(s) for s in path.source[np.flatnonzero(path.critical)][[0, -1]]] == [g.critical[2][0], 4725]


def test_bad_blocks_and_orders_are_clear_errors(ctx):
    n = len(ctx["g"].t)
    with pytest.raises(AdaptationError, match="permutation"):
        run(ctx, ctx["objects"], [0, 0])
    with pytest.raises(AdaptationError, match="adjacent"):
        run(ctx, ctx["objects"], [0, 1], blocks=[(0, 100), (200, n)])
    with pytest.raises(AdaptationError):
        run(ctx, ctx["objects"], [0], blocks=[(0, n + 5)])
    with pytest.raises(AdaptationError, match="cuts the critical episode"):
        run(ctx, ctx["objects"], [1, 0], blocks=[(0, 1000), (1000, n)])


# ---------------------------------------------------------------- shortest_order

def cost(path):
    return path_cost(path.positions, path.quaternions)


def far_knife_near_fork(ctx):
    """The second pair's object (the fork) nearest the robot, the knife far off beyond the
    placemat (Scheme II makes the swapped order more than 0.1 m shorter here)."""
    objects = dict(ctx["objects"])
    objects["knife"] = (0.45, -0.60, objects["knife"][2], *objects["knife"][3:])
    objects["fork"] = (0.45, 0.25, objects["fork"][2], *objects["fork"][3:])
    return objects


def test_shortest_order_keeps_the_taught_order_in_the_demonstration_setup(ctx):
    kw = {"names": ctx["names"], "engagement_samples": ctx["samples"]}
    assert shortest_order(ctx["g"], ctx["objects"], ctx["start"], ctx["blocks"], **kw) == (0, 1)
    assert shortest_order(ctx["g"], ctx["objects"], ctx["start"], ctx["blocks"], max_permutations=1, **kw) == (0, 1)


@pytest.mark.parametrize("limit", [720, 1])  # exhaustive, greedy
def test_shortest_order_swaps_when_the_second_pair_is_nearest(ctx, limit):
    objects = far_knife_near_fork(ctx)
    kw = {"names": ctx["names"], "engagement_samples": ctx["samples"]}
    assert shortest_order(ctx["g"], objects, ctx["start"], ctx["blocks"], max_permutations=limit, **kw) == (1, 0)
    costs = {o: cost(run(ctx, objects, list(o))) for o in ((0, 1), (1, 0))}
    assert costs[(1, 0)] < costs[(0, 1)] - 0.05


def test_three_blocks_exhaustive_matches_brute_force(ctx):
    blocks = [(300, 1400), (1400, 3000), (3000, 4918)]
    objects = far_knife_near_fork(ctx)
    kw = {"names": ctx["names"], "engagement_samples": ctx["samples"]}
    best = shortest_order(ctx["g"], objects, ctx["start"], blocks, **kw)
    costs = {o: cost(run(ctx, objects, list(o), blocks=blocks)) for o in itertools.permutations(range(3))}
    assert costs[best] == pytest.approx(min(costs.values()))
