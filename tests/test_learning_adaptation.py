"""Adaptation to a new setup (§3.3.4): blending weights, task path, progress-driven following."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.bench.synthetic_demo import generate
from teachbot.tasks import load_task
from adapting import adapt_result

from teachbot.execution.following import FollowerSettings, PathFollower, follow
from teachbot.hardware.scene import load_scene
from teachbot.learning.adaptation import (
    AdaptationError,
    MissingObjectError,
    TaskPath,
    adapt,
    nearest_symmetric,
    round_frame,
)
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.learner import Learner

KNIFE_MOVE = (np.array([0.04, -0.06, 0.0]), Rotation.from_euler("z", 25, degrees=True))
PLACEMAT_MOVE = (np.array([-0.05, 0.03, 0.0]), Rotation.from_euler("z", -15, degrees=True))


def moved(pose, move):
    """``move`` (a rigid transform in the world) applied to ``pose``."""
    t, r = move
    p = np.asarray(pose, dtype=float)
    return tuple(np.concatenate([r.apply(p[:3]) + t, (r * Rotation.from_quat(p[3:])).as_quat()]))


def apply(move, positions):
    t, r = move
    return r.apply(positions) + t


@pytest.fixture(scope="module")
def learned(learned_lay_out_table):
    return learned_lay_out_table


@pytest.fixture(scope="module")
def setups(learned):
    g = learned.generalization
    demo_objects = {o.name: tuple(o.pose) for o in learned.demo.objects}
    new_objects = dict(demo_objects)
    new_objects["knife"] = moved(demo_objects["knife"], KNIFE_MOVE)
    new_objects["placemat"] = moved(demo_objects["placemat"], PLACEMAT_MOVE)
    start = tuple(np.concatenate([g.positions[0], g.quaternions[0]]))
    new_start = tuple(np.concatenate([g.positions[0] + [0.03, 0.05, -0.02],
                                      (Rotation.from_euler("y", 10, degrees=True)
                                       * Rotation.from_quat(g.quaternions[0])).as_quat()]))
    return demo_objects, start, new_objects, new_start


def quat_angle(a, b):
    return 2 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=1)), 0, 1))


@pytest.mark.parametrize("scheme", ["I", "II"])
def test_demonstration_setup_gives_gamma_w_back(learned, setups, scheme):
    objects, start, _, _ = setups
    g = learned.generalization
    path = adapt_result(learned, objects, start, scheme=scheme)
    assert path.positions == pytest.approx(g.positions, abs=1e-9)
    assert quat_angle(path.quaternions, g.quaternions).max() < 1e-6


def test_weights_meet_their_boundary_conditions(learned, setups):
    objects, start, _, _ = setups
    path = adapt_result(learned, objects, start)
    g = learned.generalization
    assert np.all((path.lambda1 >= 0) & (path.lambda1 <= 1)) and np.all((path.lambda2 >= 0) & (path.lambda2 <= 1))
    for b, h in g.critical:  # eq. 3-17: λ1 = 1 throughout every critical episode
        assert np.all(path.lambda1[b:h + 1] == 1.0) and np.all(path.critical[b:h + 1])
    assert path.lambda2[0] == 1.0
    for ix in g.indices:
        lo = ix.previous + 1 if ix.previous else 0
        assert np.all(path.lambda1[lo:ix.p + 1] == 0.0)
        assert np.all(np.diff(path.lambda1[ix.p:ix.b + 1]) >= 0)
        assert np.all(np.diff(path.lambda2[lo:ix.q + 1]) <= 0) and np.all(path.lambda2[ix.q + 1:ix.h] == 0)
        if ix.previous:  # eq. 3-21: λ2 = 1 at each departure
            assert path.lambda2[ix.previous] == 1.0 and path.lambda2[ix.previous + 1] > 0.99
    assert path.engagements == [ix.h for ix in g.indices]


@pytest.mark.parametrize("scheme", ["I", "II"])
def test_critical_episodes_move_exactly_with_their_objects(learned, setups, scheme):
    _, _, objects, start = setups
    g = learned.generalization
    path = adapt_result(learned, objects, start, scheme=scheme)
    names = [o.name for o in learned.demo.objects]
    checked = {"knife": 0, "placemat": 0, "fork": 0}
    for dock in g.docking:
        name = names[dock.object_index]
        move = {"knife": KNIFE_MOVE, "placemat": PLACEMAT_MOVE}.get(name, (np.zeros(3), Rotation.identity()))
        sl = slice(dock.start, dock.end + 1)
        assert path.positions[sl] == pytest.approx(apply(move, g.positions[sl]), abs=1e-9)
        expect = (move[1] * Rotation.from_quat(g.quaternions[sl])).as_quat()
        assert quat_angle(path.quaternions[sl], expect).max() < 1e-6
        checked[name] += 1
    assert checked == {"knife": 1, "placemat": 2, "fork": 1}


@pytest.mark.parametrize("scheme", ["I", "II"])
def test_path_starts_at_the_robot_and_is_continuous(learned, setups, scheme):
    _, _, objects, start = setups
    g = learned.generalization
    path = adapt_result(learned, objects, start, scheme=scheme)
    assert path.positions[0] == pytest.approx(np.asarray(start[:3]), abs=1e-12)
    assert quat_angle(path.quaternions[:1], np.asarray([start[3:]]))[0] < 1e-9
    taught = np.linalg.norm(np.diff(g.positions, axis=0), axis=1).max()
    steps = np.linalg.norm(np.diff(path.positions, axis=0), axis=1)
    assert steps.max() < 2 * taught + 1e-3  # no jump anywhere, segment joins included
    assert quat_angle(path.quaternions[1:], path.quaternions[:-1]).max() < np.radians(2.0)
    assert np.allclose(np.linalg.norm(path.quaternions, axis=1), 1.0)


def test_schemes_differ_outside_critical_episodes_only(learned, setups):
    _, _, objects, start = setups
    one = adapt_result(learned, objects, start, scheme="I")
    two = adapt_result(learned, objects, start, scheme="II")
    crit = one.critical
    assert np.abs(one.positions[crit] - two.positions[crit]).max() < 1e-9
    assert np.abs(one.positions[~crit] - two.positions[~crit]).max() > 1e-3
    # Scheme II pivots the first object-oriented frame on the robot's current position (Fig 3-5)
    assert two.frames[0][1][:3] == pytest.approx(start[:3])


def test_missing_object_and_bad_scheme_are_clear_errors(learned, setups):
    objects, start, _, _ = setups
    without = {k: v for k, v in objects.items() if k != "fork"}
    with pytest.raises(MissingObjectError, match="fork"):
        adapt_result(learned, without, start)
    with pytest.raises(AdaptationError):
        adapt_result(learned, objects, start, scheme="III")
    g = learned.generalization
    by_index = {i: p for i, p in enumerate(o.pose for o in learned.demo.objects)}
    path = adapt(g, by_index, start)  # objects may be keyed by index as well
    assert path.positions == pytest.approx(g.positions, abs=1e-9)


@pytest.fixture(scope="module")
def followed(learned, setups):
    _, _, objects, start = setups
    path = adapt_result(learned, objects, start)
    return path, {s: follow(path, settings=FollowerSettings(speed_scale=s)) for s in (0.5, 1.0)}


@pytest.mark.parametrize("scale", [0.5, 1.0])
def test_follower_honours_the_speed_limits(followed, scale):
    path, runs = followed
    run, st = runs[scale], FollowerSettings(speed_scale=scale)
    dt = run.period_s
    lin = np.linalg.norm(np.diff(run.positions, axis=0), axis=1) / dt
    ang = quat_angle(run.quaternions[1:], run.quaternions[:-1]) / dt
    s_before = run.progress[:-1]
    v_taught = scale * np.maximum(path.linear_speed[s_before], st.min_linear_m_s)
    w_taught = scale * np.maximum(path.angular_speed[s_before], st.min_angular_rad_s)
    crit = path.critical[s_before]
    tol = 1 + 1e-6
    assert np.all(lin[crit] <= v_taught[crit] * tol) and np.all(ang[crit] <= w_taught[crit] * tol + 1e-9)
    assert np.all(lin <= np.minimum(v_taught * st.relax_max, scale * st.max_linear_m_s) * tol)
    assert np.all(ang <= np.minimum(w_taught * st.relax_max, scale * st.max_angular_rad_s) * tol + 1e-9)
    assert np.all(np.diff(run.progress) >= 0)


def test_follower_stops_at_every_engagement_and_at_the_end(followed):
    path, runs = followed
    for run in runs.values():
        assert [h for h, _ in run.reached] == path.engagements
        for h, t in run.reached:
            k = int(np.searchsorted(run.t, t))
            assert run.positions[k] == pytest.approx(path.positions[h], abs=1e-6)
        assert run.positions[-1] == pytest.approx(path.positions[-1], abs=1e-6)
        assert run.progress[-1] == path.n - 1
    assert runs[0.5].duration > 1.8 * runs[1.0].duration


def test_follower_keeps_the_taught_speed_in_critical_episodes(learned, setups):
    objects, start, _, _ = setups
    path = adapt_result(learned, objects, start)
    run = follow(path)
    lin = np.linalg.norm(np.diff(run.positions, axis=0), axis=1) / run.period_s
    s = run.progress[:-1]
    moving = path.critical[s] & (path.linear_speed[s] > 0.005)
    ratio = lin[moving] / path.linear_speed[s][moving]
    assert moving.sum() > 500
    assert np.median(ratio) == pytest.approx(1.0, abs=0.05)
    # in the demonstration setup the followed poses stay on Γ_W
    g = learned.generalization
    d = np.min(np.linalg.norm(run.positions[::10, None, :] - g.positions[None, ::2, :], axis=2), axis=1)
    assert d.max() < 5e-3


def _line_path(critical: bool):
    """A straight path whose points lie twice as far apart as the taught speed covers per period."""
    n = 60
    t = np.arange(n) * 0.02
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n) * 0.004  # 0.2 m/s apart per 0.02 s ...
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return TaskPath(t=t, positions=pos, quaternions=quat, lambda1=np.zeros(n), lambda2=np.zeros(n),
                    critical=np.full(n, critical), segment=np.zeros(n, dtype=int), engagements=[n - 1],
                    linear_speed=np.full(n, 0.1), angular_speed=np.zeros(n))  # ... but taught at 0.1 m/s


def test_limits_relax_gradually_only_outside_critical_episodes():
    st = FollowerSettings(period_s=0.02, relax_growth=1.1, relax_max=1.5)
    strict = follow(_line_path(True), settings=st)
    relaxed = follow(_line_path(False), settings=st)
    assert strict.linear_limit[1:].max() == pytest.approx(0.1)
    speeds = np.linalg.norm(np.diff(relaxed.positions, axis=0), axis=1) / 0.02
    assert speeds.max() == pytest.approx(0.15) and speeds[0] == pytest.approx(0.1)
    growth = relaxed.linear_limit[2:] / relaxed.linear_limit[1:-1]
    assert growth.max() == pytest.approx(1.1) and growth.min() >= 1 / 1.1 - 1e-9  # gradually
    assert relaxed.duration < strict.duration
    assert relaxed.positions[-1] == pytest.approx(strict.positions[-1])



def _turning_path(engagements):
    """60 points 20 ms apart turning 90 degrees about z in place, taught as standing still."""
    n = 60
    t = np.arange(n) * 0.02
    quat = Rotation.from_euler("z", np.linspace(0.0, 90.0, n)[:, None], degrees=True).as_quat()
    return TaskPath(t=t, positions=np.zeros((n, 3)), quaternions=quat, lambda1=np.zeros(n), lambda2=np.zeros(n),
                    critical=np.zeros(n, dtype=bool), segment=np.zeros(n, dtype=int), engagements=engagements,
                    linear_speed=np.zeros(n), angular_speed=np.zeros(n))


def test_a_stretch_followed_in_joint_space_keeps_the_taught_time():
    st = FollowerSettings(period_s=0.02)
    # by pose, the turn is paced by the angular floor: far slower than it was taught
    by_pose = PathFollower(_turning_path([59]), settings=st)
    for _ in range(59):
        by_pose.step()
    assert by_pose.progress < 30
    # by time: one taught period per control period, half as fast at half speed
    for scale, periods in ((1.0, 59), (0.5, 118)):
        f = PathFollower(_turning_path([59]), settings=FollowerSettings(period_s=0.02, speed_scale=scale))
        for k in range(periods):
            assert not f.finished
            f.step_by_time()
            assert f.progress == int((k + 1) * scale + 1e-9)
        assert f.finished and f.progress == 59
        assert np.allclose(f.pose[3:], _turning_path([59]).quaternions[59])
    # it never passes an engagement before the hand has acted there
    f = PathFollower(_turning_path([20, 59]), settings=st)
    for _ in range(40):
        f.step_by_time()
    assert f.progress == 20 and f.waiting_at == 20
    f.proceed()
    f.step_by_time()
    assert f.progress == 21

def test_pour_liquid_keeps_grasp_and_pour_poses_relative_to_bottle_and_cup():
    tk = load_task("pour_liquid")
    result = Learner().learn(demonstration_from_dict(generate(tk, load_scene("pour_liquid_demo"), 3)), tk)
    assert result.success
    g = result.generalization
    objects = {o.name: tuple(o.pose) for o in result.demo.objects}
    objects["bottle"] = moved(objects["bottle"], PLACEMAT_MOVE)
    objects["cup"] = moved(objects["cup"], KNIFE_MOVE)
    start = tuple(np.concatenate([g.positions[0] + [0.0, -0.04, 0.03], g.quaternions[0]]))
    path = adapt_result(result, objects, start)  # Scheme II
    grasp, pour, release = path.engagements
    b = next(b for b, h in g.critical if h == grasp)
    assert path.positions[b:grasp + 1] == pytest.approx(apply(PLACEMAT_MOVE, g.positions[b:grasp + 1]), abs=1e-9)
    assert path.positions[pour] == pytest.approx(apply(KNIFE_MOVE, g.positions[pour:pour + 1])[0], abs=1e-9)
    assert path.positions[release] == pytest.approx(g.positions[release], abs=1e-9)  # the table did not move
    run = follow(path)
    assert [h for h, _ in run.reached] == [grasp, pour, release]


# ---------------------------------------------------------------- the online follower


def test_path_follower_reproduces_follow_period_by_period(followed):
    path, runs = followed
    run = runs[1.0]
    f = PathFollower(path)
    assert path.source.tolist() == list(range(path.n))
    poses, reached = [f.pose], []
    while not f.finished:
        if f.waiting_at is not None:
            reached.append(f.waiting_at)
            assert np.allclose(f.step(), poses[-1])  # it holds there until the hand has acted
            f.proceed()
            continue
        poses.append(f.step())
        assert len(poses) < 100000
    poses = np.array(poses)
    assert reached == path.engagements
    assert poses.shape[0] == run.positions.shape[0]
    assert np.allclose(poses[:, :3], run.positions) and np.allclose(np.abs(np.sum(poses[:, 3:] * run.quaternions, axis=1)), 1)


def test_path_follower_waits_at_an_engagement_until_proceed(followed):
    path, _ = followed
    f = PathFollower(path)
    while f.waiting_at is None:
        f.step()
    h = f.waiting_at
    assert h == path.engagements[0] and f.progress == h
    assert np.allclose(f.pose[:3], path.positions[h], atol=1e-6)
    held = f.pose
    for _ in range(20):
        assert np.allclose(f.step(), held)
    assert f.progress == h
    f.proceed()
    f.step()
    assert f.progress > h and f.waiting_at is None


def test_skip_to_jumps_the_progress_and_passes_the_stops_before(followed):
    path, _ = followed
    f = PathFollower(path)
    while f.waiting_at is None:
        f.step()
    target = path.engagements[2] - 5  # past the second engagement
    f.skip_to(target)
    f.proceed()
    assert f.progress == target
    seen = []
    while not f.finished:
        if f.waiting_at is not None:
            seen.append(f.waiting_at)
            f.proceed()
        f.step()
    assert seen == path.engagements[2:]


def test_speed_scale_change_takes_effect_at_the_next_step():
    path = _line_path(True)
    f = PathFollower(path, settings=FollowerSettings(period_s=0.02))
    a = f.pose.copy()
    b = f.step()
    assert np.linalg.norm(b[:3] - a[:3]) == pytest.approx(0.1 * 0.02)
    f.speed_scale = 0.5
    c = f.step()
    assert np.linalg.norm(c[:3] - b[:3]) == pytest.approx(0.05 * 0.02)
    f.speed_scale = 1.0
    d = f.step()
    assert np.linalg.norm(d[:3] - c[:3]) == pytest.approx(0.1 * 0.02)


def test_refresh_after_an_in_place_change_of_the_path():
    path = _line_path(True)
    f = PathFollower(path, settings=FollowerSettings(period_s=0.02))
    for _ in range(5):
        f.step()
    path.positions[:, 2] += 0.01  # feedback: "move more up" by 1 cm and "roll more right", in place
    turned = Rotation.from_euler("x", 10, degrees=True).as_quat()
    path.quaternions[:] = turned
    f.refresh()
    while not f.finished:
        f.step()
    assert f.pose[2] == pytest.approx(0.01)
    assert f.pose[:3] == pytest.approx(path.positions[-1])
    assert abs(f.pose[3:] @ turned) == pytest.approx(1.0)


def test_frames_of_symmetric_and_round_objects():
    mat = (0.6, 0.0, 0.1, *Rotation.from_euler("z", -68, degrees=True).as_quat())
    turned = nearest_symmetric(mat, np.radians(44), np.pi)  # the same mat, seen the other way round
    assert Rotation.from_quat(turned[3:]).as_euler("xyz", degrees=True)[2] == pytest.approx(112)
    assert turned[:3] == pytest.approx(mat[:3])
    demo_cup = (0.768, -0.245, 0.109, *Rotation.from_euler("z", -2, degrees=True).as_quat())
    cup = (0.722, 0.194, 0.109, 0, 0, 0, 1)  # on the other side of the robot
    frame = round_frame(cup, demo_cup)
    turn = np.degrees(np.arctan2(0.194, 0.722) - np.arctan2(-0.245, 0.768))
    assert Rotation.from_quat(frame[3:]).as_euler("xyz", degrees=True)[2] == pytest.approx(-2 + turn)
