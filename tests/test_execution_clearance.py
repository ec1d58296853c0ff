"""Clearance over the objects on the table (execution/clearance.py): hand-made paths and blocks."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from types import SimpleNamespace

from teachbot.execution.clearance import (CLEARANCE_M, FINGER_DEPTH_M, Footprint, clear_path, footprints,
                                          required_lift, smooth_lift)

DOWN = Rotation.from_euler("y", 50, degrees=True).as_quat()  # the taught tool tilt


def line(y0, y1, z, n=201, x=0.45):
    positions = np.column_stack([np.full(n, x), np.linspace(y0, y1, n), np.full(n, z)])
    return positions, np.tile(DOWN, (n, 1)), np.zeros(n, dtype=bool)


def block(name, x, y, top, base=0.109, half=(0.08, 0.027), yaw=0.0):
    return Footprint(name, x, y, yaw, half, base, top)


def test_the_hand_is_raised_over_a_block_taller_than_its_path_and_nowhere_else():
    p, q, crit = line(-0.3, 0.3, 0.30)
    lift = required_lift(p, q, crit, [], [block("box", 0.45, 0.0, 0.35)])
    over = np.abs(p[:, 1]) < 0.02
    assert np.all(lift[over] == pytest.approx(0.35 + CLEARANCE_M + FINGER_DEPTH_M - 0.30))
    assert np.all(lift[np.abs(p[:, 1]) > 0.2] == 0)  # far from the block's footprint
    low = required_lift(p, q, crit, [], [block("box", 0.45, 0.0, 0.25)])
    assert not np.any(low)  # a lower block is cleared as it is


def test_what_the_hand_carries_hangs_below_it_and_must_clear_too():
    p, q, crit = line(-0.3, 0.3, 0.30)
    crit[:3] = True
    fork = block("fork", 0.45, -0.3, 0.222, base=0.109)  # grasped 0.30 - 0.109 above its base
    knife = block("knife", 0.45, 0.1, 0.222, base=0.109)
    carried = required_lift(p, q, crit, [(1, "close", "fork")], [fork, knife])
    empty = required_lift(p, q, crit, [], [fork, knife])
    over_knife = np.abs(p[:, 1] - 0.1) < 0.01
    # the fork's bottom (0.109 at the close) passes at the knife's base height: far too low
    assert np.all(carried[over_knife] == pytest.approx(0.222 + CLEARANCE_M + (0.30 - 0.109) - 0.30))
    assert not np.any(empty[over_knife])  # the empty hand clears the knife
    # the object engaged at the next hand event is not an obstacle: the hand is going to it
    to_knife = required_lift(p, q, crit, [(1, "close", "fork"), (200, "open", "knife")], [fork, knife])
    assert not np.any(to_knife[over_knife])


def test_an_object_stays_where_it_was_put():
    # carry a box from y = -0.3 to y = 0.0, put it down, come back low over where it now stands
    p1, q1, _ = line(-0.3, 0.0, 0.30, n=101)
    p2, q2, _ = line(0.0, -0.3, 0.23, n=101)
    p, q = np.vstack([p1, p2[1:]]), np.vstack([q1, q2[1:]])
    crit = np.zeros(len(p), dtype=bool)
    crit[[0, 1, 99, 100, 101]] = True
    box = block("box", 0.45, -0.3, 0.222)
    lift = required_lift(p, q, crit, [(0, "close", "box"), (100, "open", "mat"), (200, "close", "cup")], [box])
    back = (np.arange(len(p)) > 101) & (np.abs(p[:, 1]) < 0.03)
    assert np.any(back) and np.all(lift[back] == pytest.approx(0.222 + CLEARANCE_M + FINGER_DEPTH_M - 0.23))
    assert np.all(lift[(np.arange(len(p)) > 170)] == 0)  # where it stood before is free now


def test_the_rise_is_smooth_covers_the_need_and_leaves_critical_stretches_alone():
    n = 400
    t = np.arange(n) * 0.02
    lift = np.zeros(n)
    lift[180:220] = 0.05
    crit = np.zeros(n, dtype=bool)
    crit[:20] = crit[380:] = True
    rise = smooth_lift(lift, t, crit)
    assert np.all(rise[180:220] >= 0.05 - 1e-12) and np.all(rise[crit] == 0)
    assert np.max(np.abs(np.diff(rise))) < 0.05 / 10  # no step: it ramps over about half a second
    path = SimpleNamespace(positions=np.zeros((n, 3)), quaternions=np.tile(DOWN, (n, 1)), critical=crit, t=t)
    assert clear_path(path, [], []) == 0.0 and not np.any(path.positions)


def test_footprints_leave_out_supports_and_read_extents_along_the_object():
    seen = [SimpleNamespace(name="table", pose=(0.58, 0, 0, 0, 0, 0, 1), height=0.109,
                            features=SimpleNamespace(length=1.5, width=0.7)),
            SimpleNamespace(name=None, pose=(0.5, 0.1, 0.109, *Rotation.from_euler("z", 30, degrees=True).as_quat()),
                            height=0.113, features=SimpleNamespace(length=0.164, width=0.054))]
    (box,) = footprints(seen)
    assert box.name is None and box.half == pytest.approx((0.082, 0.027)) and box.top == pytest.approx(0.222)
    assert np.degrees(box.yaw) == pytest.approx(30)


def test_a_raised_path_keeps_the_taught_timing():
    p, q, crit = line(-0.3, 0.3, 0.30)
    crit[:5] = crit[-5:] = True
    t = np.arange(len(p)) * 0.02
    steps = np.full(len(p) - 1, 0.003)  # 3 mm per 20 ms step: 0.15 m/s ...
    steps[90:110] = 0.0  # ... but for a pause over the middle
    p[:, 1] = -0.3 + np.concatenate([[0.0], np.cumsum(steps)])
    speed = np.append(steps / 0.02, 0.0)
    path = SimpleNamespace(positions=p.copy(), quaternions=q, critical=crit, t=t, linear_speed=speed.copy())
    tall = block("box", 0.45, p[95, 1], 0.36)
    rise = clear_path(path, [], [tall])
    assert rise >= 0.36 + CLEARANCE_M + FINGER_DEPTH_M - 0.30
    step = np.linalg.norm(np.diff(path.positions, axis=0), axis=1)
    moving = step > 1e-9
    # each step takes its taught 20 ms: the climb where the teacher paused included
    assert np.allclose(step[moving] / path.linear_speed[:-1][moving], 0.02)
    assert np.all(path.positions[crit] == p[crit])


def test_the_object_a_pour_is_aimed_at_is_no_obstacle_on_the_way_to_it():
    p, q, crit = line(-0.3, 0.0, 0.30, n=101)
    crit[:2] = True
    bottle = block("bottle", 0.45, -0.3, 0.30, base=0.109, half=(0.04, 0.04))
    cup = block("cup", 0.45, 0.0, 0.20, base=0.109, half=(0.04, 0.04))
    toward = required_lift(p, q, crit, [(0, "close", "bottle"), (100, "pour", "cup")], [bottle, cup])
    assert not np.any(toward)
    past = required_lift(p, q, crit, [(0, "close", "bottle"), (100, "open", "table")], [bottle, cup])
    assert np.any(past[np.abs(p[:, 1]) < 0.05] > 0)  # carried over the cup to somewhere else: raised
