"""The one-shot learner (§3.3.1–3.3.3).

Segmentation → elimination → assignment, with retry at lower δ_T; then the boundary
refinement (``refinement``) and, on success, generalization. Stage-3 step recordings
(``stepwise``) are learned first and feed the expectations, the coarse hypotheses and
the docking poses.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.engagement import (
    EngagedObject,
    Engagement,
    engagement_episode,
    find_engagements,
    infer_object_names,
)
from teachbot.learning.coverage import Coverage, compatibility, known, task_coverage
from teachbot.learning.cues import CueTiming, cue_support, starts_demonstration
from teachbot.learning.failure import FailureCause, LearningFailure, hand_action_problem, object_problem
from teachbot.learning.episodes import Episode, KeyEvent, build_episodes, eliminate_false_episodes, episode_validity, key_events
from teachbot.learning.generalization import critical_offsets, generalize_trajectory
from teachbot.learning.matching import (MOTION_TABLE, EpisodeScene, MotionExpectation, match_probability,
                                       phase_log_odds, task_expectations)
from teachbot.learning.phases import PhaseTimeline, detect_phases
from teachbot.learning.prior import SubtaskPrior, prior_support
from teachbot.learning.stepwise import (StepRecording, StepResult, expectations_with_steps, learn_steps,
                                       step_hints)
from teachbot.learning.objective import AssignmentProblem, evaluate
from teachbot.learning.optimizers import AssignmentResult, coarse_to_fine, dynamic_program
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.refinement import refine_boundaries
from teachbot.learning.segmentation import (SegmentationPoints, Votes, compute_votes, docking_exclusions,
                                            segmentation_points, skill_exclusions)
from teachbot.learning.signals import SegmentationSignal, significant_minima
from teachbot.learning.structure import generalize_structure
from teachbot.learning.task import TaskStructure

LEARNING_FORMAT = "teachbot-learning/1"
SKILL_NAMES = {"close": "close hand", "open": "open hand", "pour": "pour"}


@dataclass(frozen=True)
class PrimitiveSpan:
    """The time span of the demonstration assigned to one primitive subtask."""

    primitive: str
    start: float
    end: float
    first_episode: int | None
    last_episode: int | None


@dataclass(frozen=True)
class PrimitiveSkill:
    skill: str  # "close hand", "open hand", "pour"
    t: float
    index: int
    primitive: str | None = None


@dataclass
class PhaseModel:
    """The contract applied to one demonstration: its phases, what each primitive covers,
    c_j(t) per sample (``coverage.compatibility``, shape (n, m)) and the change instants."""

    timeline: PhaseTimeline
    coverage: list[Coverage]
    fit: np.ndarray
    cumulative: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.cumulative = np.vstack([np.zeros((1, self.fit.shape[1])), np.cumsum(self.fit, axis=0)])

    @property
    def points(self) -> list[int]:
        """The change instants and their options (``PhaseChange.options``): all are candidates."""
        return sorted(set(c.index for c in self.timeline.changes) | set(self.timeline.option_points))

    def zone(self, index: int) -> tuple[int, int] | None:
        return self.timeline.zone_of(index)

    def episode_fit(self, start: int, end: int, j: int) -> float:
        """Mean c_j over the samples (start, end] of an episode."""
        a, b = start + 1, end + 1
        if b <= a:
            return float(self.fit[min(end, len(self.fit) - 1), j])
        return float((self.cumulative[b, j] - self.cumulative[a, j]) / (b - a))

    def applies_to(self, j: int) -> bool:
        """Whether P(S_j | E) comes from the phases: for every primitive once the contract applies
        (a primitive whose verb is unknown fits the phases its neighbours leave, ``coverage``)."""
        return True

    def validate(self, episodes: list[Episode], events: list[KeyEvent]) -> None:
        """An episode from one phase change (or hand action, or end) to the next is a whole
        phase: valid (P(E) = 1, eq. 3-6), however short or still — a pour hardly moves the
        hand, a fine adjustment hardly goes anywhere."""
        last = self.timeline.n - 1
        marks = set(self.points) | {e.index for e in events} | {0, last}
        for e in episodes:
            if e.start in marks and e.end in marks:
                e.p_valid = 1.0


def phase_model(votes: Votes, task: TaskStructure, params: LearningParameters) -> PhaseModel | None:
    """The contract's phases and coverage for this demonstration, or None when it does not apply
    (no verb of the task is in the contract's table, or the hand actions form no pick-and-place)."""
    coverage = task_coverage(task.primitives)
    if not params.use_phases or not known(coverage):
        return None
    ctx = votes.context
    demo = ctx.demo
    pours = [k.index for k in (votes.of("pour").candidates if votes.of("pour") else [])]
    timeline = detect_phases(demo.t, ctx.positions, ctx.quaternions, demo.gripper, pours, params.phases)
    if timeline is None or not timeline.changes:
        return None
    return PhaseModel(timeline, coverage, compatibility(timeline, coverage))


@dataclass
class Attempt:
    """One pass at a δ_T factor."""

    threshold_factor: float
    points: SegmentationPoints
    kept: list[int]
    removed: list[int]
    episodes: list[Episode]
    problem: AssignmentProblem
    result: AssignmentResult


@dataclass
class LearningResult:
    success: bool
    score: float
    task: TaskStructure
    demo: Demonstration
    votes: Votes
    attempts: list[Attempt]
    episodes: list[Episode]
    assignment: tuple[int, ...]
    spans: list[PrimitiveSpan]
    engagements: list[Engagement]
    objects: list[EngagedObject]
    skills: list[PrimitiveSkill]
    seconds: float
    generalization: object | None = None
    structure: object | None = None
    #: the step recordings, each learned on its own (``stepwise.StepResult``)
    steps: list = field(default_factory=list)
    chosen: int = -1  # index of the attempt whose result this is
    #: the contract's phases and coverage, when they applied (``PhaseModel``)
    phases: PhaseModel | None = None
    #: why the learning failed, in structured form (``failure.LearningFailure``), or None
    failure: object | None = None

    @property
    def final(self) -> Attempt:
        return self.attempts[self.chosen]

    @property
    def segmentation_times(self) -> list[float]:
        t = self.demo.t
        return [float(t[i]) for i in self.final.kept]

    @property
    def removed_times(self) -> list[float]:
        t = self.demo.t
        return [float(t[i]) for i in self.final.removed]

    def primitive_at(self, times: np.ndarray) -> np.ndarray:
        """Index of the primitive each time belongs to (per-sample labelling)."""
        ends = np.array([s.end for s in self.spans])
        idx = np.searchsorted(ends, np.asarray(times, dtype=float), side="left")
        return np.clip(idx, 0, len(self.spans) - 1)

    def to_json(self) -> dict:
        """The `teachbot-learning/1` object of the design brief."""
        return {
            "format": LEARNING_FORMAT,
            "success": bool(self.success),
            "score": float(self.score),
            "segmentation_points": self.segmentation_times,
            "removed_points": self.removed_times,
            "episodes": [{"start": e.t_start, "end": e.t_end, "p_valid": float(e.p_valid)} for e in self.episodes],
            "assignment": [{"primitive": s.primitive, "start": s.start, "end": s.end} for s in self.spans],
            "objects": [{"name": o.name, "engaged_at": o.engaged_at, "name_inferred": o.name_inferred}
                        for o in self.objects],
            "primitive_skills": [{"skill": s.skill, "t": s.t} for s in self.skills],
            "seconds": float(self.seconds),
            "failure": self.failure.to_json() if self.failure is not None else None,
        }


def cue_boundaries(votes: Votes, episodes: list[Episode], window_s: float) -> np.ndarray:
    """cue_after[i] = 1 when the boundary after E_i is the segmentation point T_l^V of a vocal
    cue (eq. 3-11): the last one before the cue (teachers respond late) within ``window_s``,
    else the nearest within it; a hand action next to the cue takes precedence. A cue announcing the first
    step marks the start of the demonstration, not a transition, and is not counted."""
    out = np.zeros(len(episodes), dtype=int)
    demo = votes.context.demo
    cues = [e.t for e in demo.events_of("cue") if "first" not in e.text.lower()]
    if not cues or len(episodes) < 2:
        return out
    ends = np.array([e.t_end for e in episodes[:-1]])
    keyed = np.array([bool(set(e.events) & {"close", "open"}) for e in episodes[:-1]])
    for c in cues:
        gap = np.abs(ends - c)
        near = int(np.argmin(gap))
        before = np.flatnonzero((ends <= c + 0.25) & (gap <= window_s))
        if len(before):
            near = int(before[-1])  # a teacher speaks after the transition (response delay, §3.3.1.1)
        if keyed.any():
            # a cue beside a hand action refers to that transition
            k = int(np.argmin(np.where(keyed, gap, np.inf)))
            if gap[k] <= window_s / 2:
                near = k
        if gap[near] <= window_s:
            out[near] = 1
    return out


def cue_phase_boundaries(votes: Votes, episodes: list[Episode], phases: PhaseModel,
                         timing: CueTiming) -> np.ndarray:
    """Φ weights (eq. 3-11) of the boundaries after each episode under the cue timing model
    (``cues``): only changes of motion phase can be supported; each cue supports the one it
    fits nearest before it, never the cue's own instant."""
    out = np.zeros(len(episodes))
    if len(episodes) < 2:
        return out
    demo = votes.context.demo
    t = demo.t
    cues = [e.t for e in demo.events_of("cue") if not starts_demonstration(e.text)]
    if not cues:
        return out
    eligible, zones, secondary = [], [], []
    primary = {c.index for c in phases.timeline.changes}
    for i, e in enumerate(episodes[:-1]):
        zone = phases.zone(e.end)
        if zone is not None:
            eligible.append(i)
            zones.append((float(t[zone[0]]), float(t[zone[1]])))
            secondary.append(e.end not in primary)
    support = cue_support(cues, zones, timing, float(t[phases.timeline.first_motion]), secondary)
    out[eligible] = support
    return out


def episode_scene(votes: Votes, episodes: list[Episode], params: LearningParameters) -> EpisodeScene:
    """Named object positions, self-weighted mean episode length, hand positions, V̄ (for P(S|E))."""
    positions = {}
    for o in votes.context.demo.objects:
        if o.name and o.name not in positions:
            positions[o.name] = o.position
    lengths = np.array([e.path_length for e in episodes])
    return EpisodeScene(positions, float(np.sum(lengths ** 2) / max(np.sum(lengths), 1e-12)),
                        votes.context.positions, params.gripper_length_m, votes.mean_speed)


def build_problem(votes: Votes, episodes: list[Episode], engagements: list[Engagement],
                  task: TaskStructure, params: LearningParameters, table=MOTION_TABLE,
                  expectations: Sequence[MotionExpectation] | None = None,
                  phases: PhaseModel | None = None, priors: Sequence[SubtaskPrior] = (),
                  events: Sequence[KeyEvent] = ()) -> AssignmentProblem:
    """Tabulate P(E_i, S_j) (eq. 3-7), hand actions, cue boundaries and named engagements.

    With ``phases`` (the contract applies), P(S_j | E_i) of a primitive whose verb the
    contract knows comes from the phases the episode lies in (``phase_log_odds``) and the
    cues support the phase changes they fit (``cue_phase_boundaries``); primitives with
    unknown verbs keep the reference's motion expectations (``match_probability``).
    ``priors`` (subtasks learned before, ``prior``) add their votes to the cue boundaries, anchored on
    the hand actions among ``events``.
    """
    demo = votes.context.demo
    prims = task.primitives
    n, m = len(episodes), len(prims)
    scene = episode_scene(votes, episodes, params)
    engaged_in: list[list[str | None]] = [[] for _ in range(n)]
    for g in engagements:
        name = demo.objects[g.object_index].name if g.object_index is not None else None
        engaged_in[engagement_episode(g, episodes)].append(name)
    likelihood = np.zeros((n, m))
    named = np.zeros((n, m), dtype=int)
    if expectations is None:
        expectations = task_expectations(prims, table)
    for i, e in enumerate(episodes):
        for j, p in enumerate(prims):
            if phases is not None and phases.applies_to(j):
                odds = np.exp(phase_log_odds(e, p, phases.episode_fit(e.start, e.end, j), tuple(engaged_in[i])))
                likelihood[i, j] = odds / (1.0 + odds)
            else:
                likelihood[i, j] = match_probability(e, p, expectations[j], scene, tuple(engaged_in[i]))
            names = set(p.slots.object_names())
            named[i, j] = sum(1 for nm in engaged_in[i] if nm and nm in names)
    joint = likelihood * np.array([e.p_valid for e in episodes])[:, None] if n else likelihood
    cue_after = (cue_phase_boundaries(votes, episodes, phases, params.cue_timing) if phases is not None
                 else cue_boundaries(votes, episodes, params.cue_window_s)).astype(float)
    if priors and n > 1:
        shown = [(e.kind, float(demo.t[e.index])) for e in events if e.kind in ("close", "open")]
        support = prior_support(priors, [p.name for p in prims], [tuple(p.hand_actions) for p in prims], shown,
                                np.array([e.t_end for e in episodes[:-1]]), params.prior_window_s,
                                params.prior_weight)
        cue_after[: n - 1] = np.minimum(1.0, cue_after[: n - 1] + support)
    return AssignmentProblem(joint=joint, hands=[tuple(h for h in e.events if h in ("close", "open"))
                                                 for e in episodes],
                             required=[tuple(p.hand_actions) for p in prims],
                             cue_after=cue_after, named=named,
                             kappa=params.kappa, likelihood=likelihood)


class Learner:
    """Learns a demonstrated task; configuration through the constructor only.

    optimizer: "dp" (exact dynamic program) or "coarse-to-fine" (Table 3-1).
    """

    def __init__(self, params: LearningParameters | None = None,
                 signals: Sequence[SegmentationSignal] | None = None, optimizer: str = "dp",
                 generalize: bool = True, motion_table=MOTION_TABLE) -> None:
        self.params = params or LearningParameters()
        self.signals = signals
        if optimizer not in ("dp", "coarse-to-fine"):
            raise ValueError("optimizer is 'dp' or 'coarse-to-fine'")
        self.optimizer = optimizer
        self.generalize = generalize
        self.motion_table = motion_table

    def _optimize(self, problem: AssignmentProblem, hints) -> AssignmentResult:
        if self.optimizer == "dp":
            return dynamic_program(problem)
        return coarse_to_fine(problem, hints, self.params.brute_force_limit)

    def learn(self, demo: Demonstration, task: TaskStructure,
              stepwise_ends: Sequence[tuple[str, float]] = (),
              steps: Sequence[StepRecording] = (), priors: Sequence[SubtaskPrior] = ()) -> LearningResult:
        """Learn ``task`` from the whole demonstration ``demo`` and any step recordings.

        Segment, eliminate, assign; on J(χ*) < −κ2/2 lower δ_T and retry (§3.3.2);
        then the boundary refinement and, on success, generalization (§3.3.3).
        ``steps`` are stage-3 recordings of single subtasks (``StepRecording``): each is
        learned on its own and serves as extra data for its primitives' expectations
        and as a coarse hypothesis (see ``stepwise``); the results are in
        ``LearningResult.steps``. ``stepwise_ends`` are (primitive name, time in this
        demonstration) pairs known otherwise; they become one more coarse hypothesis.
        ``priors`` are what earlier demonstrations showed of subtasks this task reuses (``prior``):
        votes for the partition, anchored on this demonstration's hand actions.
        """
        started = time.perf_counter()
        step_results = learn_steps(self, task, steps) if steps else []
        expectations = expectations_with_steps(task_expectations(task.primitives, self.motion_table),
                                               [s for s in step_results if s.success])
        out = self._learn(demo, task, stepwise_ends, expectations, step_results, self.generalize, priors)
        out.steps = step_results
        out.seconds = time.perf_counter() - started
        return out

    def learn_single(self, demo: Demonstration, task: TaskStructure) -> LearningResult:
        """Learn one recording without generalization (used for step recordings)."""
        started = time.perf_counter()
        out = self._learn(demo, task, (), task_expectations(task.primitives, self.motion_table), [], False)
        out.seconds = time.perf_counter() - started
        return out

    def _learn(self, demo: Demonstration, task: TaskStructure, stepwise_ends: Sequence[tuple[str, float]],
               expectations: Sequence[MotionExpectation], step_results: Sequence[StepResult],
               generalize: bool, priors: Sequence[SubtaskPrior] = ()) -> LearningResult:
        p = self.params
        votes = compute_votes(demo, p, self.signals)
        phases = phase_model(votes, task, p)
        ignored = frozenset(phases.timeline.hands.ignored) if phases is not None else frozenset()
        events = key_events(votes, ignored)
        engagements = find_engagements(demo, votes.context.positions, events, p.engagement_radius_m)
        attempts: list[Attempt] = []
        limit = -p.kappa[1] / 2.0
        for factor in (p.vote_threshold_factor,) + tuple(p.retry_vote_threshold_factors):
            points = segmentation_points(votes, factor)
            candidates = points.indices if phases is None else phase_candidates(votes, points, phases)
            keep = frozenset(phases.points) if phases is not None else frozenset()
            elim = eliminate_false_episodes(votes, candidates, events, p.episode_threshold_factor, keep)
            episodes = self._episodes(votes, elim.points, events, phases)
            problem = build_problem(votes, episodes, engagements, task, p, self.motion_table, expectations, phases,
                                    priors, events)
            ends = list(stepwise_ends)
            if step_results and self.optimizer != "dp":
                first = _spans(task, episodes, dynamic_program(problem).assignment, demo)
                ends += step_hints(step_results, first, votes.cumulative_distance, demo.t)
            hints = self._hints(ends, task, episodes)
            result = self._optimize(problem, hints)
            attempt = Attempt(factor, points, elim.points, elim.removed, episodes, problem, result)
            if phases is not None and phases.timeline.option_points:
                attempt = self._without_unused_options(votes, events, engagements, task, expectations, phases,
                                                       attempt, priors)
            attempts.append(attempt)
            result, problem = attempt.result, attempt.problem
            if result.score >= limit and strained_subtasks(problem, result.assignment, p.strained_likelihood) == 0:
                break
        final = _chosen(attempts, limit, p.strained_likelihood)
        success = final.result.score >= limit
        if success and p.refine_boundaries and phases is None:
            refined = self._refine(votes, events, engagements, task, final, expectations, priors)
            if refined is not None:
                attempts.append(refined)
                final = refined
        out = self._complete(demo, task, votes, events, engagements, attempts, final, success,
                             step_results if generalize else None, check_objects=True)
        out.phases = phases
        if not out.success and out.failure is None:
            out.failure = explain_failure(out)
        return out

    def _episodes(self, votes: Votes, points: Sequence[int], events: list[KeyEvent],
                  phases: PhaseModel | None) -> list[Episode]:
        """The episodes between segmentation points, with P(E) (eq. 3-6; whole phases are valid)."""
        episodes = build_episodes(votes, list(points), events)
        for e, pv in zip(episodes, episode_validity(episodes, votes.mean_speed, self.params.eta)):
            e.p_valid = float(pv)
        if phases is not None:
            phases.validate(episodes, events)
        return episodes

    def _without_unused_options(self, votes: Votes, events: list[KeyEvent], engagements: list[Engagement],
                                task: TaskStructure, expectations: Sequence[MotionExpectation],
                                phases: PhaseModel, attempt: Attempt,
                                priors: Sequence[SubtaskPrior] = ()) -> Attempt:
        """The attempt's episodes with only the options (``PhaseChange.options``) the assignment put a
        subtask boundary at: the others were only offered for the cues to choose from, and the
        episodes (the critical ones of the generalization among them) stay those the change's
        own reading gives. J is evaluated on the result; the attempt stays as it was when that
        would fail where it succeeded."""
        p = self.params
        episodes, assignment = attempt.episodes, attempt.result.assignment
        bounds = {episodes[i].end for i in range(len(episodes) - 1) if assignment[i] != assignment[i + 1]}
        options = set(phases.timeline.option_points)
        unused = (options - bounds) & set(attempt.kept)
        if not unused:
            return attempt
        base_phases = frozenset(c.index for c in phases.timeline.changes)
        candidates = [i for i in phase_candidates(votes, attempt.points, phases, with_options=False)]
        elim = eliminate_false_episodes(votes, candidates, events, p.episode_threshold_factor, base_phases)
        kept = sorted(set(elim.points) | bounds)
        new_episodes = self._episodes(votes, kept, events, phases)
        ends = np.array([episodes[i].end for i in range(len(episodes))])
        new_assignment = tuple(int(assignment[min(int(np.searchsorted(ends, e.end, side="left")), len(ends) - 1)])
                               for e in new_episodes)
        problem = build_problem(votes, new_episodes, engagements, task, p, self.motion_table, expectations, phases,
                                priors, events)
        try:
            result = replace(attempt.result, assignment=new_assignment, terms=evaluate(problem, new_assignment))
        except ValueError:
            return attempt
        limit = -p.kappa[1] / 2.0
        if result.score < limit <= attempt.result.score:
            return attempt
        removed = sorted(set(attempt.removed) | (set(attempt.kept) - set(kept)))
        return Attempt(attempt.threshold_factor, attempt.points, kept, removed, new_episodes, problem, result)

    def _complete(self, demo: Demonstration, task: TaskStructure, votes: Votes, events: list[KeyEvent],
                  engagements: list[Engagement], attempts: list[Attempt], final: Attempt, success: bool,
                  step_results: Sequence[StepResult] | None, check_objects: bool = False) -> LearningResult:
        """The result of a chosen assignment; generalized when it succeeded (``step_results``
        None: no generalization). ``check_objects``: an object the task grasps that was not
        seen or never grasped makes the learning fail (``failure.object_problem``)."""
        p = self.params
        spans = _spans(task, final.episodes, final.result.assignment, demo)
        objects = infer_object_names(demo, engagements, final.episodes, list(final.result.assignment),
                                     task.primitives)
        failure = object_problem(demo, task.primitives, objects) if check_objects and success else None
        if failure is not None:
            success = False
        skills = []
        for ev in events:
            ep = engagement_episode(Engagement(ev.index, 0.0, ev.kind, None), final.episodes)
            prim = task.primitives[final.result.assignment[ep]].name if final.episodes else None
            skills.append(PrimitiveSkill(SKILL_NAMES[ev.kind], float(demo.t[ev.index]), ev.index, prim))
        out = LearningResult(success=success, score=final.result.score, task=task, demo=demo, votes=votes,
                             attempts=attempts, episodes=final.episodes, assignment=final.result.assignment,
                             spans=spans, engagements=engagements, objects=objects, skills=skills, seconds=0.0,
                             chosen=attempts.index(final), failure=failure)
        if success and step_results is not None:
            extra: dict = {}
            for step in step_results:
                if step.success:
                    for key, offsets in critical_offsets(step.result, step.first, p).items():
                        extra.setdefault(key, []).extend(offsets)
            out.generalization = generalize_trajectory(out, p, extra)
            out.structure = generalize_structure(out)
        return out

    def learn_partition(self, result: LearningResult, spans: Sequence[tuple[str, float, float]]) -> LearningResult:
        """The partition the teacher confirmed, learned as given (§3.3.5: the teacher corrects
        the segmentation by voice when the learning could not find one on its own).

        The teacher's boundaries join the segmentation points of the learner's chosen attempt;
        every resulting episode belongs to the teacher's span its middle falls in. The result is
        generalized like a successful learning (its score stays the learner's, for the record).
        """
        demo, task, votes = result.demo, result.task, result.votes
        names = [pr.name for pr in task.primitives]
        spans = [(str(n), float(a), float(b)) for n, a, b in spans]
        if [n for n, _, _ in spans] != names:
            raise ValueError("the partition must name the task's primitive subtasks in order")
        events = key_events(votes, frozenset(result.phases.timeline.hands.ignored) if result.phases else frozenset())
        t = np.asarray(demo.t, dtype=float)
        last = len(t) - 1
        cuts = {int(np.clip(np.searchsorted(t, b), 1, last - 1)) for _, _, b in spans[:-1] if t[0] < b < t[-1]}
        final = result.final
        points = sorted(set(int(i) for i in final.kept) | cuts)
        episodes = build_episodes(votes, points, events)
        starts = [a for _, a, _ in spans]
        assignment = []
        for e in episodes:
            middle = 0.5 * (e.t_start + e.t_end)
            j = max(0, int(np.searchsorted(starts, middle, side="right")) - 1)
            assignment.append(max(j, assignment[-1]) if assignment else j)
        chosen = replace(final.result, assignment=tuple(assignment), method="teacher")
        attempt = Attempt(final.threshold_factor, final.points, points, list(final.removed), episodes,
                          final.problem, chosen)
        attempts = list(result.attempts) + [attempt]
        out = self._complete(demo, task, votes, events, result.engagements, attempts, attempt, True,
                             result.steps)
        out.steps = result.steps
        out.phases = result.phases
        return out

    def _refine(self, votes: Votes, events: list[KeyEvent], engagements: list[Engagement], task: TaskStructure,
                attempt: Attempt, expectations: Sequence[MotionExpectation],
                priors: Sequence[SubtaskPrior] = ()) -> Attempt | None:
        """The second pass (``refinement``): free subtask boundaries move to the candidate
        instants that best explain their subtasks; J is evaluated on the result."""
        p = self.params
        demo = votes.context.demo
        admissible = ~(docking_exclusions(demo, votes.context.positions, votes.context.quaternions, p)
                       | skill_exclusions(votes))
        candidates = refinement_candidates(votes, admissible, p) + list(attempt.kept)
        prims = task.primitives
        engaged = [(g.index, demo.objects[g.object_index].name if g.object_index is not None else None)
                   for g in engagements]
        ref = refine_boundaries(votes, events, attempt.episodes, attempt.result.assignment, prims,
                                expectations,
                                episode_scene(votes, attempt.episodes, p), engaged, candidates)
        if ref is None or not ref.moved:
            return None
        old = {a for a, _ in ref.moved}
        kept = sorted((set(attempt.kept) - old) | set(ref.after))
        episodes = build_episodes(votes, kept, events)
        for e, pv in zip(episodes, episode_validity(episodes, votes.mean_speed, p.eta)):
            e.p_valid = float(pv)
        problem = build_problem(votes, episodes, engagements, task, p, self.motion_table, expectations,
                                priors=priors, events=events)
        bounds = np.array(ref.after)
        assignment = tuple(int(np.searchsorted(bounds, e.end, side="left")) for e in episodes)
        result = AssignmentResult(assignment, evaluate(problem, assignment),
                                  attempt.result.method + " + refined boundaries", attempt.result.hypotheses)
        if result.score < -p.kappa[1] / 2.0:
            return None
        removed = sorted(set(attempt.removed) | old)
        return Attempt(attempt.threshold_factor, attempt.points, kept, removed, episodes, problem, result)

    @staticmethod
    def _hints(stepwise_ends, task: TaskStructure, episodes: list[Episode]) -> list[list[tuple[int, int]]]:
        if not stepwise_ends or not episodes:
            return []
        names = [pr.name for pr in task.primitives]
        anchors = []
        for name, t_end in stepwise_ends:
            if name not in names:
                continue
            j = names.index(name)
            i = next((k for k, e in enumerate(episodes) if e.t_start < t_end <= e.t_end), len(episodes) - 1)
            if not anchors or (i > anchors[-1][0] and j > anchors[-1][1]):
                anchors.append((i, j))
        return [anchors] if anchors else []


def phase_candidates(votes: Votes, points: SegmentationPoints, phases: PhaseModel,
                     with_options: bool = True) -> list[int]:
    """Segmentation points when the contract applies: the changes of motion phase, the key
    events, and the MSV candidates of eq. 3-5 outside the transition zones (inside a zone
    its own instant stands for it). The cues' own instants are no candidates: a cue supports
    the phase change it fits (``cue_phase_boundaries``)."""
    cue = votes.of("cue")
    cue_points = {k.index for k in cue.candidates} if cue is not None else set()
    key = {k.index for s in votes.signals if s.key_event for k in s.candidates}
    inside = np.zeros(len(votes.total), dtype=bool)
    for c in phases.timeline.changes:
        for lo, hi in (c.zone, *(z for _, z in (c.options if with_options else ()))):
            inside[lo:hi + 1] = True
    own = phases.points if with_options else [c.index for c in phases.timeline.changes]
    out = set(own) | (key & set(points.indices))
    for i in points.indices:
        if i not in key and i not in cue_points and not inside[i]:
            out.add(i)
    last = len(votes.total) - 1
    return sorted(i for i in out if 0 < i < last)


def refinement_candidates(votes: Votes, admissible: np.ndarray, params: LearningParameters) -> list[int]:
    """Instants a subtask boundary may move to in the second pass (``refinement``).

    The cues, the MSV candidates with μ beside the maxima (§5.2.3), and every MSV
    candidate that is a clear slow-down: the MSV rises at least
    ``refine_min_depth_ratio`` times above it on both sides before it falls lower
    (a ratio, so it holds for any teacher's speed). Ripples inside one pause are not
    clear slow-downs, so the pass chooses between slow-downs, not among ripples.
    Only instants outside the docking and pour regions of eq. 3-5 are admissible.
    """
    clear = set(significant_minima(votes.context.msv, params.refine_min_depth_ratio).tolist())
    out: list[int] = []
    for sig in votes.signals:
        if sig.key_event:
            continue
        for k in sig.candidates:
            i = k.index
            if admissible[i] and (sig.kind != "msv" or k.mu >= params.mu_beside_maximum or i in clear):
                out.append(i)
    return sorted(set(out))


def explain_failure(result: LearningResult) -> LearningFailure:
    """The likely cause of a failed assignment (J(χ*) < −κ2/2, §3.3.2): a hand action the
    teacher introduced that the demonstration does not show, or one it shows that no subtask
    has; more subtasks than segments; else the subtask whose segments match it least."""
    shown = [e.kind for e in key_events(result.votes, frozenset(result.phases.timeline.hands.ignored)
                                         if result.phases else frozenset())]
    hands = hand_action_problem(result.task.primitives, shown)
    if hands is not None:
        return hands
    final = result.final
    terms = final.result.terms
    names = [p.name for p in result.task.primitives]
    if terms.omega:
        used = set(final.result.assignment)
        empty = next((names[j] for j in range(len(names)) if j not in used), None)
        return LearningFailure(FailureCause.TOO_FEW_SEGMENTS, primitive=empty)
    lik = final.problem.likelihood
    if lik is not None and len(final.result.assignment):
        best = np.zeros(len(names))
        for i, j in enumerate(final.result.assignment):
            best[j] = max(best[j], lik[i, j])
        return LearningFailure(FailureCause.UNCLEAR, primitive=names[int(np.argmin(best))])
    return LearningFailure(FailureCause.UNCLEAR)


def strained_subtasks(problem: AssignmentProblem, assignment: Sequence[int], below: float = 0.65) -> int:
    """Subtasks none of whose episodes matches them well (every P(S|E) < ``below``).

    Such a subtask was given an episode only because it needed one: a segmentation
    point is probably missing, so the learner also tries a lower δ_T (§3.3.2 lowers
    δ_T when the assignment fails; this extends the same remedy to a strained one).
    """
    if problem.likelihood is None:
        return 0
    best = np.zeros(problem.n_primitives)
    for i, j in enumerate(assignment):
        best[j] = max(best[j], problem.likelihood[i, j])
    return int(np.sum(best < below))


def _chosen(attempts: list[Attempt], limit: float, below: float) -> Attempt:
    """The successful attempt with the fewest strained subtasks (highest δ_T on ties),
    else the last attempt."""
    good = [a for a in attempts if a.result.score >= limit]
    if not good:
        return attempts[-1]
    return min(good, key=lambda a: strained_subtasks(a.problem, a.result.assignment, below))


def _spans(task: TaskStructure, episodes: list[Episode], assignment: Sequence[int],
           demo: Demonstration) -> list[PrimitiveSpan]:
    """Contiguous primitive spans covering the demonstration, in primitive order.

    A primitive left without an episode (a failed assignment) gets an empty span at
    the boundary where it would sit.
    """
    out = []
    cursor = float(demo.t[0])
    for j, prim in enumerate(task.primitives):
        mine = [i for i, a in enumerate(assignment) if a == j]
        if mine:
            end = episodes[mine[-1]].t_end
            out.append(PrimitiveSpan(prim.name, cursor, end, mine[0], mine[-1]))
            cursor = end
        else:
            out.append(PrimitiveSpan(prim.name, cursor, cursor, None, None))
    if out:
        last = out[-1]
        out[-1] = PrimitiveSpan(last.primitive, last.start, float(demo.t[-1]), last.first_episode, last.last_episode)
    return out


def learn(demo: Demonstration, task: TaskStructure, params: LearningParameters | None = None,
          optimizer: str = "dp") -> LearningResult:
    """Convenience wrapper around ``Learner``."""
    return Learner(params, optimizer=optimizer).learn(demo, task)
