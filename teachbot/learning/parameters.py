"""Learning parameters of the reference (§5.2.3), gathered in one value object.

Every threshold that depends on the demonstration is stored as a factor of a
statistic of that demonstration (mean MSV, mean vote, mean episode probability,
mean speed), so nothing is tied to one teacher's speed or one task's length.
"""

from __future__ import annotations

from dataclasses import dataclass, field


#: the first part of a departure (m) that keeps to the object just engaged (λ2 = 1): the fingers
#: leave what they released or grasped the way the teacher's did, before the path blends on
DEPARTURE_HOLD_M = 0.06
#: the last part of an approach (m) before its docking episode that already keeps to the object
#: (λ1 = 1): the hand comes down onto the object the way the teacher's did, not across it while
#: the path still blends from where it came from (a setup whose object stands higher, or far
#: from the demonstration's, otherwise drags the open fingers sideways into it)
APPROACH_HOLD_M = 0.12


@dataclass(frozen=True)
class SignalParameters:
    """Weight w_k (eq. 3-4) and proximity factor of one segmentation signal.

    The proximity factor ``spread`` gives c_k = 1 / (spread · V̄²) of eq. 3-3,
    where V̄ is the mean linear speed of the demonstration (§5.2.3).
    """

    weight: float
    spread: float


@dataclass(frozen=True)
class PhaseParameters:
    """Thresholds of the phase detector; all relative, or in gripper lengths, or in seconds."""

    #: speeds below this fraction of the 99th percentile speed are rest (and below twice the 5th percentile)
    floor_fraction: float = 0.015
    #: a valley separates two movements when the speed there is below 1/ratio of both peaks
    valley_depth_ratio: float = 2.0
    #: a transition zone is where the speed stays below min + fraction · (lower peak − min)
    zone_fraction: float = 0.2
    #: a fine movement peaks below this fraction of the fastest movement of its stretch …
    fine_fraction: float = 0.5
    #: … or, before a grasp, below the geometric mean of the fastest movement and the teacher's fine
    #: speed (nearer the one than the other, in ratio: a teacher whose fine steps are quick) …
    fine_geometric: bool = True
    #: … and below this many times the last movement before the hand acts (the teacher's own
    #: fine speed), so a quick correction after an undershoot stays with its reach
    fine_speed_factor: float = 2.0
    #: when the last movement before the hand acts is itself not slow by these rules, but within
    #: ``fine_speed_factor`` of the teacher's usual fine speed, the movements no faster than it are
    #: the fine ones (it is the teacher's fine speed by definition)
    fine_own_last: bool = True
    #: a rest between two movements: the speed stays below max(factor · floor, fraction · lower
    #: peak) for at least ``rest_s``; movements without a rest between them form one burst
    rest_floor_factor: float = 1.5
    rest_fraction: float = 0.2
    rest_s: float = 0.15
    #: a movement has stopped where its speed falls below this fraction of its peak (or to rest)
    stop_fraction: float = 0.05
    #: a creep toward the point where the hand acts gets this much closer (m) to count as moving
    creep_min_m: float = 0.004
    #: a fine movement begins within this distance (m) of where the hand acts
    fine_reach_m: float = 0.16
    #: farther than ``fine_free_m`` from where the hand acts, a fine movement brings the hand closer
    #: to it by at least ``fine_progress_share`` of its displacement (a slow move past or around the
    #: object is still the reach or the transport)
    fine_free_m: float = 0.03
    fine_progress_share: float = 0.25
    #: … and before a grasp, a movement that opens the fine run with less of a rest before it than
    #: after it (the reach's slow correction, joined to it) by this share: the fine grasp heads for
    #: where the hand closes, a correction of the reach goes on where the reach was aimed
    fine_grasp_progress_share: float = 0.85
    #: a movement that takes the hand this much (m) farther from where it acts is no fine
    #: adjustment, however near it starts (a reach that passed the object backs off to dock)
    fine_retreat_m: float = 0.03
    #: a movement at least this many times faster than every movement after it before the hand
    #: acts still belongs to the gross motion (a descent before slow fine steps)
    fine_gross_ratio: float = 2.0
    #: before a release, a movement that lowers the hand by more than this (m), mostly straight down, and is
    #: not the last one before the open is the descent, however slowly it goes: a fine place adjusts the
    #: object over its last few centimetres
    fine_place_max_drop_m: float = 0.05
    #: … "mostly straight down": the drop is at least this share of the movement's path
    fine_place_drop_share: float = 0.7
    #: where the hand backs off this much (m) from where it acts after a gross movement has stopped
    #: (too slowly to be a movement of its own), the fine adjustment begins only after the backing off
    fine_backoff_m: float = 0.01
    #: the fine adjustment begins after a gross movement's slow end has come to rest
    #: (``phases.settle_point``) when that end brought the hand at most this share of the way closer
    settle: float = 0.2
    #: the instant of a fine adjustment's onset lies this share of the way into its zone (from where the
    #: gross movement stopped to where the fine movement is seen to begin): a slow movement starts
    #: imperceptibly, so its onset is seen late (development batches: 0.5 -> 0.25 took the p90 boundary
    #: error 0.67 -> 0.64 s, teleoperated unchanged; 0.15 and 0.35 gave 0.66 and 0.64)
    fine_onset_share: float = 0.25
    #: another reading of a fine adjustment's onset (``phases._fine_options``) is offered where the
    #: movement leading into it is at least this many times faster than anything after it
    option_slowdown: float = 2.0
    #: a movement lifts when it rises by at least this share of its path
    lift_vertical_share: float = 0.5
    #: a rising movement that also travels is clear of the support this high above the grasp (m)
    lift_clear_m: float = 0.03
    #: a movement shorter than ``lift_clear_m`` that joins the lift without a rest (a corrective
    #: sub-movement of it) is still the lift, whichever way it goes
    lift_corrections: bool = True
    #: a descent ends at the fine place and falls at least this much (m), moving sideways at most
    #: ``descent_slope`` times as much as it falls (plus ``descent_slack_m``)
    descent_min_m: float = 0.02
    descent_slope: float = 0.5
    descent_slack_m: float = 0.015
    #: re-grasp: close, open, close again within this time (s) and path (m)
    regrasp_s: float = 12.0
    regrasp_path_m: float = 0.08
    #: a pour turns the hand at least this much (rad); it has turned back below this fraction of it
    pour_min_angle_rad: float = 0.35
    pour_back_fraction: float = 0.1


@dataclass(frozen=True)
class CueTiming:
    """When a cue is said relative to the motion onset of the primitive it announces (s)."""

    lead_s: float = 0.5
    lag_s: float = 1.5
    #: tolerance for the measured onset (the averaging filter and the zone's edges)
    slack_s: float = 0.5
    #: Φ of a cue that fits its boundary, as a fraction of κ3: a cue alone does not outweigh
    #: the motion of a whole phase (P(S|E) of one episode), but decides between equals
    weight: float = 0.6


@dataclass(frozen=True)
class LearningParameters:
    """All parameters of §5.2.3 (SI units: metres, seconds, radians)."""

    gripper_length_m: float = 0.070
    #: averaging filter applied to the recorded trajectory before eq. 3-1
    filter_window_s: float = 0.3
    #: δ_MSV = factor · mean MSV (eq. 3-2)
    msv_threshold_factor: float = 1.0
    #: beyond eq. 3-2: a local minimum above δ_MSV is still a candidate when it lies
    #: below this fraction of the lower of its two neighbouring supra-mean peaks
    #: (a clear valley between two movements that overlap); None keeps eq. 3-2 exact
    msv_valley_ratio: float | None = 0.35
    #: a local MSV minimum is a minimum of the motion, not a ripple of the tracking
    #: noise, when the MSV around it rises at least this many times above it
    msv_min_depth_ratio: float = 2.0
    msv: SignalParameters = SignalParameters(weight=0.10, spread=50.0)
    gripper: SignalParameters = SignalParameters(weight=0.56, spread=2.0)
    cue: SignalParameters = SignalParameters(weight=0.15, spread=1800.0)
    pour: SignalParameters = SignalParameters(weight=0.19, spread=200.0)
    #: μ of MSV candidates (§5.2.3): beside MSV maxima, then by depth
    mu_beside_maximum: float = 1.0
    mu_deep: float = 0.7
    mu_medium: float = 0.3
    mu_shallow: float = 0.1
    #: δ_T = factor · mean v(t) (eq. 3-5)
    vote_threshold_factor: float = 0.6
    #: successive factors tried when the assignment fails (§3.3.2: lower δ_T and retry)
    retry_vote_threshold_factors: tuple[float, ...] = (0.3, 0.15)
    #: beyond §3.3.2: a successful assignment that gives some subtask only episodes matching
    #: it below this P(S|E) is "strained" (a segmentation point is probably missing); the
    #: lower δ_T are then tried too and the least strained successful attempt is kept
    strained_likelihood: float = 0.65
    #: beyond §3.3.1: once assigned, free subtask boundaries may move to sub-threshold candidate
    #: instants where the subtasks' expected motions place them (``refinement``)
    refine_boundaries: bool = True
    #: a boundary may move to an MSV minimum when the MSV rises this many times above it on
    #: both sides (a clear slow-down, not a ripple of the tracking noise or of a pause)
    refine_min_depth_ratio: float = 10.0
    #: δ_E = factor · mean P(E) (eq. 3-6)
    episode_threshold_factor: float = 0.3
    #: a segmentation point is "very close" to a vocal cue within this time (eq. 3-11)
    cue_window_s: float = 2.5
    #: prior evidence of a reused subtask (``prior``): a boundary its old timing predicts supports the
    #: candidate nearest to it within this window, with this Φ weight (a fraction of κ3, below a cue's)
    prior_window_s: float = 1.0
    prior_weight: float = 0.35
    #: κ1..κ4 of eq. 3-8
    kappa: tuple[float, float, float, float] = (10000.0, 100.0, 1.0, 5.0)
    #: rotations smaller than this inside a critical episode are unintended (§6.2.1)
    unintended_rotation_rad: float = 0.0872664626  # 5 degrees
    #: an episode that runs from one engagement straight into the next (no segmentation point
    #: between) keeps only its last this-many metres of path as the critical episode
    shared_episode_critical_m: float = 0.10
    #: blending indices p_k and q_k as fractions of the distance (§5.2.3)
    blend_p_fraction: float = 0.4
    blend_q_fraction: float = 0.25
    #: λ2 stays 1 over this much of each departure before eq. 3-21's fade begins
    departure_hold_m: float = DEPARTURE_HOLD_M
    #: λ1 is 1 over this much of each approach before its docking episode b_k
    approach_hold_m: float = APPROACH_HOLD_M
    #: limits for the generalized trajectory Γ_W (eq. 3-13)
    max_speed_m_s: float = 0.5
    max_acceleration_m_s2: float = 2.0
    max_jerk_m_s3: float = 20.0
    #: an object counts as engaged when the tool is within this distance of it
    engagement_radius_m: float = 0.25
    #: brute-force groups larger than this many assignments are refused
    brute_force_limit: int = 200_000
    #: the brief's contract "What a primitive covers": boundaries at changes of motion phase
    #: and P(S|E) from the phases each name covers (False: the reference's method alone)
    use_phases: bool = True
    phases: PhaseParameters = field(default_factory=PhaseParameters)
    #: when a vocal cue is said relative to the motion it announces (``cues``)
    cue_timing: CueTiming = field(default_factory=CueTiming)

    @property
    def eta(self) -> float:
        """η of eq. 3-1: (gripper length)² converts squared angular speed to squared linear speed."""
        return self.gripper_length_m ** 2

    @property
    def delta_a(self) -> float:
        """δ_A of eq. 3-5: the gripper length."""
        return self.gripper_length_m

    @property
    def delta_n(self) -> float:
        """δ_N of eq. 3-5: a third of the gripper length."""
        return self.gripper_length_m / 3.0
