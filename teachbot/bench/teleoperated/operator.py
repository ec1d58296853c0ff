"""A scripted human operator who teleoperates the simulated arm through the real path.

The operator holds a hand-pose stream (:class:`~.motion.TrackedHand`) that the
Teleoperation Agent follows, exactly as a hand tracker's stream in a real teaching
(§4.2.2: A_R(t) = A_R(0)·(A_H(0)⁻¹·A_H(t)); the hand frame starts at the tool's pose,
so the tool imitates the hand). Every control period the operator looks (at the
simulator's ground truth of the objects — it is the human who sees the table — and at
the robot's measured tool pose, a visual delay late), decides, and moves its hand by
lognormal submovements: a primary stroke, then corrections after a reaction delay
(overshoot and correction), slow stop-and-go steps for the fine adjustment before a
grasp and before a release, pauses at the transitions between the subtasks it named
and sometimes in the middle of a transport, now and then a re-grasp (close, open,
close), vocal cues with the contract's timing (with misses, repeats and spurious
ones) and, for a pour, the vocal pour commands.

The operator's plan (where it meant each primitive to begin, which cue it meant for
which boundary) is logged for a cross-check only; the ground truth of the
demonstration comes from physics (:mod:`.physics`).

Where each parameter comes from is given in :class:`OperatorParams`. "Thesis" is the
reference (``reference/thesis.txt``); where it gives no figure, a textbook fact of human
motor control is cited and the figure is marked as such.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.bench.teleoperated.motion import (
    Hand,
    TrackedHand,
    Tremor,
    stroke,
    stroke_duration,
)
from teachbot.bench.teleoperated.names import Claims, Engagement, PhaseKey

# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class OperatorParams:
    """One teacher's habits, drawn once per demonstration from a seeded RNG (:meth:`draw`;
    the ranges below are its uniform ranges).

    Pace and fine adjustment
      * ``reach_speed`` 0.14–0.24 m/s peak hand speed of reaches and transports (the arm's
        limit is 0.25 m/s), ``rotation_rate`` 0.4–0.8 rad/s, and ``pace`` 0.8–1.3 (a
        multiplier on every stroke's duration). With the pauses below, Lay out Table's seven
        primitives take 70–120 s. The thesis' own demonstration of it ran to t ≈ 175 s (its
        Figs 6-4, 6-7, 6-8) and its subjects spent 4.3–11.4 min in the demonstration stage
        (Table 6-2, with the exploration and their difficulties with a vision tracker that
        confined the hand, §7.2); ours are faster, which also keeps the corpus affordable.
      * ``fine_speed`` 0.020–0.035 m/s peak, ``fine_step`` 12–20 mm, steps that often overlap
        and stop to look with ``fine_stop_prob`` 0.25–0.6 for ``fine_dwell`` (0.15–0.3 to
        0.4–0.7 s): the fine adjustment before a grasp or a release takes about 5–12 s — the
        thesis: "the teacher made fine adjustments before an object was grasped or placed
        (t = 136 s to 145 s)" (§6.2.1), and "the teacher usually would slow down their motion
        in the part of the trajectory between an object's docking pose and its grasping pose"
        (§7.1.2).
      * ``dock_distance`` 0.075–0.10 m back along the approach (30–50 mm above it for a foam
        block): the thesis' learner requires at least δ_A = 70 mm (the gripper's length)
        between docking and grasping pose (§5.2.3), so its teachers docked at least that far.
      * ``fitts_a`` 0.25–0.45 s, ``fitts_b`` 0.12–0.22 s/bit, ``sigma`` 0.22–0.32: stroke
        durations by Fitts' law and the lognormal's shape — human motor-control figures
        (Fitts 1954; MacKenzie 1992; Plamondon 1995), not from the thesis.
    Errors and corrections (motor-control figures, not from the thesis)
      * ``overshoot`` 0.00–0.10: the mean of (primary stroke amplitude / distance) − 1 (a
        teleoperated robot lags the hand, and operators overshoot; strokes toward a surface
        undershoot instead), ``gain_sd`` 0.04–0.07, ``lateral_sd`` 0.015–0.035: endpoint
        scatter proportional to distance (Meyer et al. 1988; Harris & Wolpert 1998).
      * ``reaction`` 0.22–0.35 s mean delay before acting on what was seen, ``visual_delay``
        0.08–0.12 s (visual feedback loop, Woodworth 1899; Keele & Posner 1968).
    Pauses (thesis §3.3.1 and §7.1.1.3: "human beings slow down their motions in the
    transition periods of action episodes"; its subjects helped the robot "implicitly by
    naturally slowing down at the transitions, or explicitly by giving ... cues")
      * ``boundary_pause_prob`` 0.55–0.95 and ``boundary_pause`` 0.5–1.4 s median
        (log-normal spread ×/÷ 1.6, 0.25–3.5 s): a pause where the teacher's own subtasks
        change.
      * ``hesitation_prob`` 0.10–0.30: a short pause (0.2–0.7 s) at a change of motion phase
        that is not a subtask boundary.
      * ``mid_transport_pause_prob`` 0.2–0.6: a stop of 0.4–1.6 s 35–70 % of the way through
        a transport, to look (the thesis' subjects lacked a good view of the workspace, §7.2).
    Cues (thesis Tables 6-4/6-5: subjects gave 0–3 segmentation cues per Lay out Table
    demonstration — mean 1.75 for its 7 primitives — and 0–2 for Pour Liquid's 3; the brief's
    contract: said from about 0.5 s before to 1.5 s after the new primitive's motion begins;
    some boundaries get none, some cues are spurious or repeated)
      * ``cue_prob`` 0.15–0.85: the chance a boundary gets a cue (the thesis' subjects were
        at the low end, 0.25–0.35); ``first_cue_prob`` 0.3–0.9 for "first step".
      * the cue's offset from the new primitive's motion onset (as the operator starts it):
        −0.5 s + 2.0 s × Beta(2, 3) (mode +0.17 s, mean +0.3 s, all within [−0.5, 1.5] s).
      * ``repeat_prob`` 0.05–0.20 (said again 0.4–1.0 s later, still within the window),
        ``spurious_prob`` 0.03–0.15 per phase change that is no boundary and per stop in a
        transport.
      * ``favourite_cue``: one of the contract's words, used 60 % of the time.
    Grasps
      * ``regrasp_prob`` 0.05–0.25 per grasp: close, open, adjust, close again (the thesis
        reports no rate; its subjects found the teleoperation hard, §7.2).
      * ``lift_height`` 0.12–0.18 m above the support, and at least 30 mm over anything
        standing on the way (the thesis' lifts clear the other foam blocks, Figs 5-2, 6-4).
      * ``grasp_depth`` 32–40 mm below a block's top, ``tilt_deg`` 48–52° (the thesis' start
        pose is tilted 50°, Table 5-1; blocks are grasped across their 50 mm); the bottle
        90 mm up, 10 mm beyond its axis, level (the grasp ``bench/adaptation`` found to hold).
    Pour (§5.2.2: the robot rolls 95° slowly on "start to pour to right", holds until "stop
    pouring", and turns back)
      * ``pour_hold`` 1.5–4.0 s after the roll has finished, before "stop pouring"; the pour
        pose beside the cup is ``bench/adaptation``'s (110 mm aside, 15 mm out, 230 mm up).
    Tracker (§4.2.2: a stereo-vision hand tracker; its rate and latency are not given)
      * ``tracker_hz`` one of 30, 40, 50, 60 (the brief: 30–60 Hz), ``tracker_latency``
        0.03–0.08 s, ``tracker_noise`` 0.05–0.15 mm, ``tremor`` 0.05–0.15 mm at 8–12 Hz and
        ``drift`` 0.2–0.6 mm below 1 Hz (physiological tremor and postural sway: motor-
        control figures, not from the thesis).
    """

    pace: float = 1.0
    reach_speed: float = 0.15
    rotation_rate: float = 0.6
    fine_speed: float = 0.015
    fine_step: float = 0.010
    fine_dwell: tuple[float, float] = (0.2, 0.6)
    fine_stop_prob: float = 0.4
    dock_distance: float = 0.11
    fitts_a: float = 0.35
    fitts_b: float = 0.17
    sigma: float = 0.27
    overshoot: float = 0.05
    gain_sd: float = 0.05
    lateral_sd: float = 0.025
    reaction: float = 0.28
    visual_delay: float = 0.10
    boundary_pause_prob: float = 0.8
    boundary_pause: float = 0.9
    hesitation_prob: float = 0.2
    mid_transport_pause_prob: float = 0.4
    cue_prob: float = 0.5
    first_cue_prob: float = 0.6
    repeat_prob: float = 0.1
    spurious_prob: float = 0.08
    favourite_cue: str = "next step"
    regrasp_prob: float = 0.12
    lift_height: float = 0.15
    grasp_depth: float = 0.040
    tilt_deg: float = 50.0
    pour_hold: float = 2.5
    pour_direction: str = "right"
    tracker_hz: float = 50.0
    tracker_latency: float = 0.05
    tracker_noise: float = 0.0003
    tremor: float = 0.0002
    drift: float = 0.0006

    @classmethod
    def draw(cls, rng: np.random.Generator) -> OperatorParams:
        u = rng.uniform
        return cls(
            pace=u(0.8, 1.3), reach_speed=u(0.14, 0.24), rotation_rate=u(0.4, 0.8),
            fine_speed=u(0.020, 0.035), fine_step=u(0.012, 0.020),
            fine_dwell=(float(u(0.15, 0.3)), float(u(0.4, 0.7))), fine_stop_prob=u(0.25, 0.6),
            dock_distance=u(0.075, 0.10),
            fitts_a=u(0.25, 0.45), fitts_b=u(0.12, 0.22), sigma=u(0.22, 0.32),
            overshoot=u(0.0, 0.10), gain_sd=u(0.04, 0.07), lateral_sd=u(0.015, 0.035),
            reaction=u(0.22, 0.35), visual_delay=u(0.08, 0.12),
            boundary_pause_prob=u(0.55, 0.95), boundary_pause=u(0.5, 1.4), hesitation_prob=u(0.10, 0.30),
            mid_transport_pause_prob=u(0.2, 0.6),
            cue_prob=u(0.15, 0.85), first_cue_prob=u(0.3, 0.9), repeat_prob=u(0.05, 0.20),
            spurious_prob=u(0.03, 0.15), favourite_cue=str(rng.choice(CUE_WORDS)),
            regrasp_prob=u(0.05, 0.25), lift_height=u(0.12, 0.18), grasp_depth=u(0.032, 0.040),
            tilt_deg=u(48.0, 52.0), pour_hold=u(1.5, 4.0),
            tracker_hz=float(rng.choice([30.0, 40.0, 50.0, 60.0])), tracker_latency=u(0.03, 0.08),
            tracker_noise=u(0.00005, 0.00015), tremor=u(0.00005, 0.00015), drift=u(0.0002, 0.0006),
        )

    def with_overrides(self, overrides: dict[str, Any] | None) -> OperatorParams:
        if not overrides:
            return self
        known = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"unknown operator parameter(s): {', '.join(unknown)}")
        return replace(self, **overrides)

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


#: The contract's cue words ("first step" is kept for the first primitive).
CUE_WORDS = ("next step", "next subtask", "then", "now", "okay next")
FIRST_CUE = "first step"
SPURIOUS_WORDS = ("now", "then", "okay next", "next step")

# ----------------------------------------------------------------------------- pose helpers

BLOCK_HEIGHT = 0.110  # foam block 160 × 50 × 110 mm (brief "Reference facts")
BOTTLE_GRASP_UP = 0.09  # finger tips 90 mm up the 160 mm bottle (bench/adaptation's tested grasp)
BOTTLE_GRASP_BEYOND = 0.010  # and 10 mm beyond its axis
POUR_SIDE, POUR_OUT, POUR_UP = 0.11, 0.015, 0.23  # tool beside/beyond/above the cup (bench/adaptation)


def _compose(a_pos, a_rot: Rotation, b_pos, b_rot: Rotation) -> tuple[np.ndarray, Rotation]:
    return np.asarray(a_pos) + a_rot.apply(b_pos), a_rot * b_rot


def _inverse(pos, rot: Rotation) -> tuple[np.ndarray, Rotation]:
    inv = rot.inv()
    return -inv.apply(pos), inv


def _pose(pos, rot: Rotation) -> tuple[float, ...]:
    return (*map(float, pos), *map(float, rot.as_quat()))


def _split(pose) -> tuple[np.ndarray, Rotation]:
    pose = np.asarray(pose, float)
    return pose[:3].copy(), Rotation.from_quat(pose[3:7])


def _tool_frame(x_axis, y_hint) -> Rotation:
    x = np.asarray(x_axis, float) / np.linalg.norm(x_axis)
    y = np.asarray(y_hint, float) - x * (x @ y_hint)
    y /= np.linalg.norm(y)
    return Rotation.from_matrix(np.column_stack([x, y, np.cross(x, y)]))


def block_grasp(obj_pose, tilt_deg: float, depth: float, along: float = 0.0) -> tuple[np.ndarray, Rotation]:
    """Tool pose grasping a foam block across its 50 mm: approach in the vertical plane of the
    block's long axis, pointing away from the robot base and tilted down ``tilt_deg``; the
    finger tips ``depth`` below the top, ``along`` m from the middle along the long axis."""
    pos, rot = _split(obj_pose)
    b = rot.apply([1.0, 0.0, 0.0])[:2]
    b /= np.linalg.norm(b)
    if b @ pos[:2] < 0:
        b = -b
    phi = math.radians(tilt_deg)
    x = np.array([math.cos(phi) * b[0], math.cos(phi) * b[1], -math.sin(phi)])
    frame = _tool_frame(x, [-b[1], b[0], 0.0])
    tip = np.array([pos[0] + along * b[0], pos[1] + along * b[1], pos[2] + BLOCK_HEIGHT - depth])
    return tip, frame


def bottle_grasp(obj_pose) -> tuple[np.ndarray, Rotation]:
    """Level approach along the direction from the robot base to the bottle."""
    pos, _ = _split(obj_pose)
    heading = math.atan2(pos[1], pos[0])
    x = np.array([math.cos(heading), math.sin(heading), 0.0])
    frame = _tool_frame(x, [-x[1], x[0], 0.0])
    return pos + x * BOTTLE_GRASP_BEYOND + np.array([0, 0, BOTTLE_GRASP_UP]), frame


# ----------------------------------------------------------------------------- the operator


@dataclass
class Utterance:
    t: float
    text: str
    kind: str  # "cue" | "pour" | "stop_pour"
    meant_for: int | None  # the boundary (after primitive i) a cue is meant for; None = spurious
    role: str  # "first", "boundary", "repeat", "spurious", "command"


class DemonstrationFailed(RuntimeError):
    """The operator could not finish the demonstration (an unreachable place, a dropped object)."""


class Operator:
    """The scripted teacher. :meth:`run` demonstrates the task and returns when it has said
    "teleoperation system stop following me"; call it after "it is ready" (the exploration)."""

    def __init__(self, sim, claims: Claims, params: OperatorParams, rng: np.random.Generator,
                 watcher=None, cue_filter=None) -> None:
        self.sim = sim
        self.arm = sim.arm
        self.cell = sim.workcell
        self.teleop = sim.teleop
        self.claims = claims
        self.p = params
        self.rng = rng
        self.watcher = watcher
        self.cue_filter = cue_filter  # text -> bool: whether the dialogue would hear it as a cue
        self.hand = Hand(self.arm.commanded_pose())
        tremor = Tremor(rng, params.tremor, params.drift, math.radians(0.05))
        self.tracker = TrackedHand(self.hand, tremor, params.tracker_hz, params.tracker_latency,
                                   params.tracker_noise, rng)
        self.tracker.still = True
        self._seen: deque[tuple[float, tuple[float, ...]]] = deque(maxlen=64)
        self._speech: list[Utterance] = []
        self.said: list[Utterance] = []
        self.unheard: list[Utterance] = []
        self.plan: list[dict[str, Any]] = []  # one entry per phase change the operator made
        self.notes: list[str] = []
        self.max_seconds = 900.0

    # ------------------------------------------------------------------ time and looking

    @property
    def now(self) -> float:
        return self.teleop.stream_time()

    def _step(self) -> None:
        """One control period of the world, with the operator's eyes and mouth."""
        now = self.now
        watched = self.watcher is not None and self.watcher.tool
        self._seen.append((now, self.watcher.tool[-1] if watched else self.arm.pose()))
        for u in [u for u in self._speech if u.t <= now + 1e-9]:
            self._speech.remove(u)
            self._utter(u)
        self.cell.step_period()
        if self.watcher is not None:
            self.watcher.observe(self.teleop.elapsed())
        if now > self.max_seconds:
            raise DemonstrationFailed("the demonstration took too long")

    def seen_tool(self) -> tuple[np.ndarray, Rotation]:
        """The tool pose as the operator sees it now: ``visual_delay`` s old."""
        target = self.now - self.p.visual_delay
        pose = self._seen[-1][1] if self._seen else self.arm.pose()
        for t, q in reversed(self._seen):
            if t <= target:
                pose = q
                break
        return _split(pose)

    def object_pose(self, name: str) -> tuple[float, ...]:
        body = self.cell.body(name)
        if body is None:
            raise DemonstrationFailed(f"there is no {name} in the workcell")
        return self.cell.object_pose(body)

    def wait(self, seconds: float) -> Iterator[None]:
        end = self.now + max(0.0, seconds)
        while self.now < end - 1e-9:
            yield

    def wait_for_hand(self, slack: float = 0.0) -> Iterator[None]:
        while self.hand.remaining(self.now) > slack:
            yield

    def react(self) -> float:
        return float(np.clip(self.rng.normal(self.p.reaction, 0.06), 0.15, 0.6))

    # ------------------------------------------------------------------ speech

    def _utter(self, u: Utterance) -> None:
        if u.kind == "pour":
            verdict = self.teleop.start_pour(self.p.pour_direction)
            if not verdict:
                raise DemonstrationFailed(f"the pour did not start: {verdict.reason}")
        elif u.kind == "stop_pour":
            self.teleop.stop_pour()
        else:
            if self.cue_filter is not None and not self.cue_filter(u.text):
                self.unheard.append(u)
                return
            self.teleop.add_event("cue", u.text)  # as the demonstration stage records a heard cue
        u.t = self.teleop.elapsed()
        self.said.append(u)

    def say(self, t: float, text: str, kind: str = "cue", meant_for: int | None = None, role: str = "boundary") -> None:
        self._speech.append(Utterance(max(t, self.now), text, kind, meant_for, role))

    def _cue_word(self) -> str:
        if self.rng.random() < 0.6:
            return self.p.favourite_cue
        return str(self.rng.choice(CUE_WORDS))

    def _cue_offset(self) -> float:
        return -0.5 + 2.0 * float(self.rng.beta(2.0, 3.0))

    def _plan_cue(self, onset: float, boundary: int | None, first: bool = False) -> None:
        if first:
            if self.rng.random() >= self.p.first_cue_prob:
                return
            word = FIRST_CUE
        else:
            if self.rng.random() >= self.p.cue_prob:
                return
            word = self._cue_word()
        t = onset + self._cue_offset()
        role = "first" if first else "boundary"
        self.say(t, word, meant_for=boundary, role=role)
        if self.rng.random() < self.p.repeat_prob:
            again = min(t + self.rng.uniform(0.4, 1.0), onset + 1.5)
            if again > t + 0.3:
                self.say(again, word if self.rng.random() < 0.7 else self._cue_word(), meant_for=boundary,
                         role="repeat")

    # ------------------------------------------------------------------ hand motion

    def _plan_stroke(self, goal_pos, goal_rot: Rotation, speed: float, width: float, gain: float,
                     lateral: float, rot_noise: float, start: float | None = None) -> float:
        """Add one stroke from the hand's intended pose toward the goal, with the operator's
        amplitude error (``gain``) and lateral scatter; returns its duration."""
        pos, rot = self.hand.final_pose()
        d = np.asarray(goal_pos, float) - pos
        dist = float(np.linalg.norm(d))
        if dist > 1e-6:
            u = d / dist
            scatter = self.rng.normal(0.0, lateral * dist, 3)
            scatter -= u * (scatter @ u)
            d = u * dist * gain + scatter
        dr = (goal_rot * rot.inv()).as_rotvec()
        angle = float(np.linalg.norm(dr))
        if angle > 1e-6:
            dr = dr * (1.0 + self.rng.normal(0.0, 0.04)) + self.rng.normal(0.0, rot_noise, 3)
        p = self.p
        duration = p.pace * stroke_duration(float(np.linalg.norm(d)), float(np.linalg.norm(dr)), speed,
                                            p.rotation_rate, p.sigma, p.fitts_a, p.fitts_b, width)
        self.hand.add(stroke(self.now if start is None else start, d, dr, duration, p.sigma))
        return duration

    def move(self, goal_pos, goal_rot: Rotation, tol: float = 0.006, tol_rot: float = math.radians(2.5),
             speed: float | None = None, gain_mean: float | None = None, careful: bool = False,
             max_corrections: int = 5) -> Iterator[None]:
        """A closed-loop aimed movement: the primary stroke, then corrections seen and made."""
        p = self.p
        speed = speed or p.reach_speed
        gain = self.rng.normal(1.0 + (p.overshoot if gain_mean is None else gain_mean - 1.0), p.gain_sd)
        if careful:  # toward a surface: no overshoot wanted
            gain = min(gain, 1.0 - abs(self.rng.normal(0.02, 0.01)))
        self._plan_stroke(goal_pos, goal_rot, speed, tol, gain, p.lateral_sd, math.radians(1.0))
        for _ in range(max_corrections):
            # a correction starts when the eye has seen where the last stroke is going
            yield from self.wait_for_hand(slack=float(self.rng.uniform(0.0, 0.12)))
            yield from self.wait(self.react() * 0.8)
            yield from self.catch_up()
            # where the tool is seen, plus what is left of the strokes under way: where it will end
            ends, ends_rot = self._predicted_end()
            hand_pos, hand_rot = self.hand.final_pose()
            err = np.asarray(goal_pos) - ends
            err_rot = (goal_rot * ends_rot.inv()).magnitude()
            if np.linalg.norm(err) <= tol and err_rot <= tol_rot:
                yield from self.wait_for_hand()
                return
            target = hand_pos + err
            target_rot = (goal_rot * ends_rot.inv()) * hand_rot
            self._plan_stroke(target, target_rot, speed * 0.5, tol, float(self.rng.normal(1.0, 0.06)),
                              p.lateral_sd * 0.6, math.radians(0.3))
        yield from self.wait_for_hand()

    def catch_up(self) -> Iterator[None]:
        """When the robot has stopped following (it refused a pose beyond its reach), bring the
        hand back to where the robot is, as a teacher does who sees the arm stand still."""
        if self.hand.busy(self.now):
            return
        seen, seen_rot = self.seen_tool()
        hand_pos, hand_rot = self.hand.pose_at(self.now)
        if np.linalg.norm(hand_pos - seen) <= 0.01 and (hand_rot * seen_rot.inv()).magnitude() <= math.radians(3.0):
            return
        before = [q for t, q in self._seen if t <= self.now - self.p.visual_delay - 0.25]
        if not before or np.linalg.norm(np.asarray(before[-1][:3]) - seen) > 0.002:
            return  # the arm is still on its way: it lags, it has not stopped
        self.notes.append(f"brought the hand back to the arm at {self.now:.1f} s")
        self._plan_stroke(seen, seen_rot, self.p.reach_speed * 0.5, 0.005, 1.0, 0.0, 0.0)
        yield from self.wait_for_hand()
        yield from self.wait(self.react())

    def _predicted_end(self) -> tuple[np.ndarray, Rotation]:
        """Where the tool will be once the strokes under way are done: where it is seen, plus
        what is left of the hand's motion (the operator's internal model of its own hand)."""
        pos, rot = self.seen_tool()
        hand_pos, hand_rot = self.hand.final_pose()
        now_pos, now_rot = self.hand.pose_at(self.now)
        return pos + (hand_pos - now_pos), (hand_rot * now_rot.inv()) * rot

    def fine_move(self, goal_pos, goal_rot: Rotation, approach, tol: float = 0.002,
                  tol_rot: float = math.radians(1.0), max_steps: int = 40) -> Iterator[None]:
        """Slow stop-and-go steps toward ``goal`` along ``approach`` (unit vector, the direction
        of travel): the sideways error is taken out first, then the hand creeps in; a step
        often starts before the last has quite ended, and now and then the operator stops to
        look."""
        p = self.p
        approach = np.asarray(approach, float) / np.linalg.norm(approach)
        for _ in range(max_steps):
            yield from self.catch_up()
            ends, ends_rot = self._predicted_end()
            err = np.asarray(goal_pos) - ends
            err_rot = (goal_rot * ends_rot.inv()).magnitude()
            if np.linalg.norm(err) <= tol and err_rot <= tol_rot:
                if not self.hand.busy(self.now):
                    return
                yield from self.wait_for_hand()
                yield from self.wait(self.react() * 0.6)
                continue
            along = float(err @ approach)
            side = err - along * approach
            if np.linalg.norm(side) > 0.003 and along > 0.01:
                step = side + approach * min(along, 0.3 * p.fine_step)  # mostly sideways first
            else:
                step = err if np.linalg.norm(err) <= p.fine_step else err * (p.fine_step / np.linalg.norm(err))
            hand_pos, hand_rot = self.hand.final_pose()
            target_rot = (goal_rot * ends_rot.inv()) * hand_rot
            duration = self._plan_stroke(hand_pos + step, target_rot, p.fine_speed, 0.002,
                                         float(self.rng.normal(1.0, 0.05)), 0.02, math.radians(0.15))
            if self.rng.random() < p.fine_stop_prob:
                yield from self.wait_for_hand()
                yield from self.wait(self.rng.uniform(*p.fine_dwell))
            else:
                yield from self.wait_for_hand(slack=0.3 * duration)
                yield from self.wait(self.p.visual_delay)

    def grip(self, closed: bool) -> Iterator[None]:
        """Close or open the hand and watch the fingers until they have done it."""
        self.hand.grip = 1 if closed else 0
        yield from self.wait(0.1 + self.p.tracker_latency)
        yield from self.wait(self.rng.uniform(0.5, 0.9) if closed else self.rng.uniform(0.4, 0.7))
        yield from self.wait(self.react())

    # ------------------------------------------------------------------ transitions

    def transition(self, before: PhaseKey | None, after: PhaseKey) -> Iterator[None]:
        """Between two motion phases: react, maybe pause, and — where the teacher's own
        subtasks change — pause more likely and perhaps say a cue."""
        owner = self.claims.owner
        p = self.p
        first = before is None
        new = owner[after]
        boundary = first or owner[before] != new
        delay = self.react()
        if first:
            delay += self.rng.uniform(0.8, 2.0)  # settles after "follow me"
        elif boundary and self.rng.random() < p.boundary_pause_prob:
            delay += float(np.clip(p.boundary_pause * math.exp(self.rng.normal(0.0, math.log(1.6))), 0.25, 3.5))
        elif not boundary and self.rng.random() < p.hesitation_prob:
            delay += self.rng.uniform(0.2, 0.7)
        onset = self.now + delay
        if boundary:
            self._plan_cue(onset, None if first else new - 1, first=first)
        elif self.rng.random() < p.spurious_prob:
            self.say(onset + self.rng.uniform(-0.3, 1.0), str(self.rng.choice(SPURIOUS_WORDS)), role="spurious")
        self.plan.append({"phase": after[1], "engagement": after[0], "onset": round(onset, 3),
                          "boundary_after": None if (first or not boundary) else new - 1})
        yield from self.wait(delay)

    # ------------------------------------------------------------------ the task

    def script(self) -> Iterator[None]:
        order = self.claims.order()
        previous: PhaseKey | None = None
        for e in self.claims.engagements:
            previous = yield from self.engagement(e, previous, order)
        yield from self.wait(self.rng.uniform(0.8, 1.8))  # rests, then "stop following me"

    def engagement(self, e: Engagement, previous: PhaseKey | None, order) -> Iterator[None]:
        p = self.p
        k = e.index
        model = self.cell.body(e.obj).spec.model if self.cell.body(e.obj) is not None else e.obj
        is_block = model not in ("bottle", "cup")

        def grasp_now():
            pose = self.object_pose(e.obj)
            if is_block:
                return block_grasp(pose, p.tilt_deg, p.grasp_depth, along=self.rng.normal(0.0, 0.004))
            return bottle_grasp(pose)

        # reach: to the docking pose, back along the approach
        yield from self.transition(previous, (k, "reach"))
        tip, frame = grasp_now()
        approach = frame.apply([1.0, 0.0, 0.0])
        # the docking pose: back along the approach and a little above it, so that neither the
        # primary stroke's overshoot nor its scatter brings a finger down on the object
        above = self.rng.uniform(0.03, 0.05) if is_block else self.rng.uniform(0.0, 0.015)
        dock = tip - approach * p.dock_distance + np.array([0, 0, above])
        yield from self.move(dock, frame, tol=0.012, tol_rot=math.radians(3.0))

        # fine grasp: creep in, close (sometimes again)
        yield from self.transition((k, "reach"), (k, "fine_grasp"))
        tip, frame = grasp_now()
        yield from self.fine_move(tip, frame, approach)
        yield from self.wait(self.rng.uniform(0.2, 0.5))
        yield from self.grip(True)
        if self.rng.random() < p.regrasp_prob:
            self.notes.append(f"re-grasp of {e.obj}")
            yield from self.grip(False)
            tip, frame = grasp_now()
            nudge = -approach * self.rng.uniform(0.002, 0.006)  # a little farther out
            yield from self.fine_move(tip + nudge, frame, approach, tol=0.0025)
            yield from self.grip(True)
        yield from self.wait(self.rng.uniform(0.2, 0.6))

        # lift: slowly off the support, then up clear of everything on the way
        yield from self.transition((k, "fine_grasp"), (k, "lift"))
        pos, rot = self.hand.final_pose()
        rise = self._lift_height(e)
        self._plan_stroke(pos + [0, 0, 0.025], rot, p.fine_speed * 2.0, 0.004, 1.0, 0.01, 0.0)
        yield from self.wait_for_hand(slack=0.15)
        yield from self.move(pos + [0, 0, rise], rot, tol=0.015, tol_rot=math.radians(4.0), gain_mean=1.0)
        self._check_held(e, "in the lift")

        # transport (to the pour, then on), descent, fine place, release, retreat
        hand_in_obj = self._hand_in_object(e)
        yield from self.transition((k, "lift"), (k, "transport"))
        last: PhaseKey = (k, "transport")
        if e.pour_into is not None:
            yield from self.pour(e, hand_in_obj)
            yield from self.transition((k, "pour"), (k, "transport2"))
            last = (k, "transport2")
        place, hover = self._place_poses(e, hand_in_obj, rise)
        yield from self.transport(hover, place[1])
        self._check_held(e, "in the transport")
        yield from self.transition(last, (k, "descent"))
        pre = (place[0] + [0, 0, self.rng.uniform(0.02, 0.045)], place[1])
        yield from self.move(*pre, tol=0.008, tol_rot=math.radians(2.5), careful=True, speed=p.reach_speed * 0.7)
        yield from self.transition((k, "descent"), (k, "fine_place"))
        yield from self.fine_move(place[0], place[1], [0.0, 0.0, -1.0], tol=0.0025)
        yield from self.wait(self.rng.uniform(0.2, 0.5))
        yield from self.grip(False)
        # retreat: the open hand backs out along the approach and up
        pos, rot = self.hand.final_pose()
        back = rot.apply([-1.0, 0.0, 0.0])
        away = pos + back * self.rng.uniform(0.06, 0.10) + np.array([0, 0, self.rng.uniform(0.02, 0.05)])
        yield from self.move(away, rot, tol=0.02, tol_rot=math.radians(5.0), speed=p.reach_speed * 0.8,
                             max_corrections=1)
        return (k, "fine_place")

    def transport(self, hover: tuple[np.ndarray, Rotation], place_rot: Rotation) -> Iterator[None]:
        """Carry to above the place, perhaps stopping midway to look."""
        p = self.p
        if self.rng.random() < p.mid_transport_pause_prob:
            pos, rot = self.hand.final_pose()
            f = self.rng.uniform(0.35, 0.7)
            mid = pos + f * (hover[0] - pos)
            mid_rot = Rotation.from_rotvec(f * (hover[1] * rot.inv()).as_rotvec()) * rot
            yield from self.move(mid, mid_rot, tol=0.03, tol_rot=math.radians(8.0), max_corrections=0)
            yield from self.wait(self.rng.uniform(0.4, 1.6))
            if self.rng.random() < p.spurious_prob:
                self.say(self.now - self.rng.uniform(0.0, 0.3), str(self.rng.choice(SPURIOUS_WORDS)), role="spurious")
        yield from self.move(hover[0], hover[1], tol=0.008, tol_rot=math.radians(2.5))

    def pour(self, e: Engagement, hand_in_obj) -> Iterator[None]:
        """Carry the bottle beside the cup, adjust, pour, hold, stop, wait for it to turn back."""
        p = self.p
        k = e.index
        cup = self.cell.body(e.pour_into)
        if cup is None:
            raise DemonstrationFailed(f"there is no {e.pour_into} to pour into")
        cup_pos, _ = _split(self.cell.object_pose(cup))
        _, rot = self.hand.final_pose()
        x = rot.apply([1.0, 0.0, 0.0])
        flat = np.array([-x[1], x[0], 0.0]) / np.linalg.norm(x[:2])
        out = np.array([x[0], x[1], 0.0]) / np.linalg.norm(x[:2])
        side = 1.0 if p.pour_direction == "right" else -1.0
        at = cup_pos + side * flat * POUR_SIDE + out * POUR_OUT + np.array([0, 0, POUR_UP])
        if not self.arm.is_reachable(_pose(at, rot)):
            raise DemonstrationFailed("the pouring pose beside the cup is out of reach")
        above = at + np.array([0, 0, self.rng.uniform(0.02, 0.05)])
        yield from self.transport((above, rot), rot)
        yield from self.fine_move(at, rot, at - above, tol=0.004)
        # "start to pour to right": said when the bottle is where the teacher wants it
        yield from self.transition((k, "transport"), (k, "pour"))
        self.say(self.now, f"start to pour to {p.pour_direction}", kind="pour", role="command")
        yield
        yield
        while not self.teleop.pour.holding:
            yield
        yield from self.wait(p.pour_hold)
        self.say(self.now, "stop pouring", kind="stop_pour", role="command")
        yield
        yield
        while self.teleop.pour.active:
            yield
        # the hand's orientation was ignored while pouring; it is the held one again

    # ------------------------------------------------------------------ what the teacher sees and decides

    def _held_body_name(self, e: Engagement) -> bool:
        body = self.cell.body(e.obj)
        left, right = self.cell.touching(body)
        return left and right

    def _check_held(self, e: Engagement, when: str) -> None:
        if not self._held_body_name(e):
            left, right = self.cell.touching(self.cell.body(e.obj))
            raise DemonstrationFailed(f"the {e.obj} slipped out of the gripper {when} (t = {self.now:.1f} s, "
                                      f"fingers touching: {left}, {right})")

    def _hand_in_object(self, e: Engagement) -> tuple[np.ndarray, Rotation]:
        obj = _split(self.object_pose(e.obj))
        tool = _split(self.arm.pose())
        return _compose(*_inverse(*obj), *tool)

    def _obstacle_top(self, e: Engagement) -> float:
        tops = []
        for body in self.cell.bodies:
            if body.spec.fixed or body.scene_object.name == e.obj:
                continue
            pose = self.cell.object_pose(body)
            tops.append(pose[2] + body.spec.height)
        return max(tops, default=0.0)

    def _lift_height(self, e: Engagement) -> float:
        body = self.cell.body(e.obj)
        z = self.cell.object_pose(body)[2]
        need = self._obstacle_top(e) + 0.03 - z
        return float(max(self.p.lift_height, need) + self.rng.uniform(0.0, 0.02))

    def _place_candidates(self, e: Engagement, target, tpos, trot) -> list[tuple[np.ndarray, float]]:
        """Where on the target the operator would put the object, most preferred first:
        (object position on the target's top, yaw)."""
        rng = self.rng
        if target.spec.model == "placemat":
            # cutlery beside each other across the mat, long side along the mat's short edge
            # (as a place setting); the first piece goes on a side of the operator's choosing
            used = getattr(self, "_mat_spots", [])
            side = -np.sign(used[0]) if used else rng.choice([-1.0, 1.0])
            u0 = side * rng.uniform(0.07, 0.10)
            mat_yaw = trot.as_euler("xyz")[2]
            scored = []
            for u in np.arange(-0.14, 0.1401, 0.02):
                if any(abs(u - v) < 0.075 for v in used):
                    continue
                for v in (0.0, 0.03, -0.03, 0.06, -0.06):
                    for yaw_off, penalty in ((math.pi / 2, 0.0), (-math.pi / 2, 0.0), (0.0, 0.25), (math.pi, 0.25)):
                        cost = abs(u - u0) + 2.0 * abs(v) + penalty + rng.uniform(0.0, 0.02)
                        local = np.array([u + rng.normal(0.0, 0.004), v + rng.normal(0.0, 0.004), 0.0])
                        yaw = mat_yaw + yaw_off + math.radians(rng.normal(0.0, 2.0))
                        scored.append((cost, tpos + trot.apply(local), yaw, u))
            scored.sort(key=lambda c: c[0])
            return [(spot, yaw, u) for _, spot, yaw, u in scored]
        # the table: back where it stood, or somewhere on the way from the cup to there
        body = self.cell.body(e.obj)
        start = np.asarray(body.scene_object.pose[:3])
        cup = self.cell.body(e.pour_into) if e.pour_into is not None else None
        cup_pos = np.asarray(self.cell.object_pose(cup)[:3]) if cup is not None else start
        yaw = Rotation.from_quat(self.object_pose(e.obj)[3:]).as_euler("xyz")[2]
        out = []
        for f in rng.permutation([0.0, 0.25, 0.45]).tolist() + [0.6, 0.7]:
            spot = start + f * (cup_pos - start)
            spot[:2] += rng.normal(0.0, 0.01, 2)
            if np.linalg.norm(spot[:2] - cup_pos[:2]) > 0.15 or cup is None:
                out.append((spot, yaw, None))
        return out

    def _place_poses(self, e: Engagement, hand_in_obj, rise: float):
        """The tool pose that puts the object on its target, and the hover above it, at the
        first reachable spot of :meth:`_place_candidates`."""
        target = self.cell.body(e.place_on)
        if target is None:
            raise DemonstrationFailed(f"there is no {e.place_on} to put the {e.obj} on")
        tpos, trot = _split(self.cell.object_pose(target))
        top = tpos[2] + target.spec.height
        travel_z = self.hand.final_pose()[0][2]
        lift_clear = float(self.rng.uniform(0.0015, 0.003))

        def reachable(pos, rot) -> bool:
            return bool(self.arm.is_reachable(_pose(pos, rot)))

        for spot, yaw, u in self._place_candidates(e, target, tpos, trot):
            obj_pos = np.array([spot[0], spot[1], top + lift_clear])
            tool_pos, tool_rot = _compose(obj_pos, Rotation.from_euler("z", yaw), *hand_in_obj)
            heading = tool_rot.apply([1.0, 0.0, 0.0])[:2]
            radial = tool_pos[:2] / max(np.linalg.norm(tool_pos[:2]), 1e-6)
            if heading @ radial < 0.0:
                continue
            back = tool_pos - tool_rot.apply([1.0, 0.0, 0.0]) * 0.10 + np.array([0, 0, 0.05])
            if not (reachable(tool_pos, tool_rot) and reachable(tool_pos + [0, 0, 0.045], tool_rot)
                    and reachable(back, tool_rot)):
                continue
            # the hover: at the travel height if the arm can, lower otherwise
            for z in (travel_z, travel_z - 0.04):
                hover = np.array([tool_pos[0], tool_pos[1], max(z, tool_pos[2] + 0.06)])
                if reachable(hover, tool_rot):
                    if u is not None:
                        self._mat_spots = [*getattr(self, "_mat_spots", []), u]
                    return (tool_pos, tool_rot), (hover, tool_rot)
        raise DemonstrationFailed(f"no reachable place for the {e.obj} on the {e.place_on}")

    # ------------------------------------------------------------------ run

    def run(self) -> None:
        """Follow, demonstrate, stop following (the record stays in the agent)."""
        self.teleop.attach(self.tracker)
        verdict = self.teleop.follow()
        if not verdict:
            raise DemonstrationFailed(f"the teleoperation did not start: {verdict.reason}")
        self.tracker.sample_at(0.0)
        self.tracker.still = False
        if self.watcher is not None:
            self.watcher.observe(self.teleop.elapsed())
        try:
            for _ in self.script():
                self._step()
            while self._speech:  # what is left to say is said before "stop following me"
                self._step()
        finally:
            self.teleop.stop_following()


__all__ = ["DemonstrationFailed", "Operator", "OperatorParams", "block_grasp", "bottle_grasp"]
