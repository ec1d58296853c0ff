"""`teachbot learn DEMO --task TASK [--json] [--plot DIR]`: offline learning of a demonstration.

This module is the glue between the grammar (subtask names → slots) and the
learner, which never imports the grammar itself.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from teachbot.errors import TeachbotError
from teachbot.tasks import load_task_with_source

def describe_result(result) -> str:
    """Plain words for people: what was found and how it was assigned."""
    lines = []
    verdict = "learned the task" if result.success else "could not assign the demonstration to the subtasks"
    lines.append(f"I {verdict} '{result.task.name}' (score J = {result.score:.2f}, "
                 f"{len(result.episodes)} segments, {len(result.final.removed)} false segments removed, "
                 f"{result.seconds:.2f} s).")
    if result.skills:
        lines.append("Primitive skills: " + ", ".join(f"{s.skill} at {s.t:.1f} s" for s in result.skills) + ".")
    if result.objects:
        lines.append("Objects engaged: " + ", ".join(
            f"{o.name or 'an unnamed object'}{' (name inferred)' if o.name_inferred else ''} at {o.engaged_at:.1f} s"
            for o in result.objects) + ".")
    for s in result.spans:
        lines.append(f"  {s.start:7.2f} – {s.end:7.2f} s  {s.primitive}")
    if not result.success:
        if getattr(result, "failure", None) is not None:
            from teachbot.dialogue.wording import Wording

            lines.append(Wording().render("learning_failure_reason", failure=result.failure))
        lines.append("Please help me: tell me where each subtask starts while I replay the demonstration.")
    return "\n".join(lines)


def step_recordings(specs) -> list:
    """Stage-3 recordings from ``SUBTASK=FILE`` texts (e.g. "grasp knife=grasp.json")."""
    from teachbot.learning.demonstration import load_demonstration
    from teachbot.learning.stepwise import StepRecording

    out = []
    for spec in specs:
        name, sep, path = str(spec).rpartition("=")
        if not sep or not name.strip() or not path.strip():
            raise TeachbotError(f"a step recording is given as SUBTASK=FILE, not '{spec}'.")
        out.append(StepRecording(" ".join(name.split()), load_demonstration(path.strip())))
    return out


def run(args) -> int:
    from teachbot.learning.demonstration import load_demonstration
    from teachbot.learning.learner import Learner

    demo = load_demonstration(args.demo)
    task, source = load_task_with_source(args.task, getattr(args, "db", None))
    print(f"learning {task.name} as {source}", file=sys.stderr)
    steps = step_recordings(getattr(args, "step", None) or ())
    try:
        result = Learner().learn(demo, task, steps=steps)
    except ValueError as exc:  # a step names a subtask the task does not have
        raise TeachbotError(f"{exc}.") from None
    if getattr(args, "plot", None):
        truth = _ground_truth(args.demo)  # for the plot only: the learner never reads it
        for path in write_plots(result, args.plot, truth):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        sys.stdout.write(json.dumps(result.to_json()) + "\n")
    else:
        print(describe_result(result))
    return 0 if result.success else 1


# --------------------------------------------------------------------------- plots
# PNG figures like the reference's Figs 6-2 (MSV), 6-3 (votes), 6-4 (trajectory with
# subtask boundaries) and 6-5 (blending weights); matplotlib is imported only here.

def _ground_truth(path) -> dict | None:
    """``ground_truth`` of a generated or independently recorded demonstration, if it has one."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    truth = data.get("ground_truth") if isinstance(data, dict) else None
    return truth if isinstance(truth, dict) and isinstance(truth.get("primitives"), list) else None


PHASE_COLOURS = {"reach": "#9ecae1", "fine grasp": "#3182bd", "lift": "#a1d99b", "transport": "#fdd0a2",
                 "descent": "#fd8d3c", "fine place": "#e6550d", "retreat": "#d9d9d9", "pour": "#bcbddc"}


def plot_phases(result, truth: dict | None, path: Path) -> Path:
    """Speed and gripper with the contract's phases (bands), the other readings of fine onsets the
    cues could choose (short dotted), the learned boundaries (solid) and, when the record has
    them, the true boundaries (dashed) and their transition zones (hatched)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    demo = result.demo
    t = demo.t
    phases = getattr(result, "phases", None)
    speed = phases.timeline.speed if phases is not None else np.sqrt(result.votes.context.msv)
    fig, ax = plt.subplots(figsize=(13, 4.2))
    handles = []
    if phases is not None:
        for seg in phases.timeline.segments:
            a, b = t[seg.start], t[min(seg.end, demo.n - 1)]
            ax.axvspan(a, b, color=PHASE_COLOURS[seg.phase.value], alpha=0.55, lw=0)
        seen = list(dict.fromkeys(seg.phase.value for seg in phases.timeline.segments))
        handles += [Patch(color=PHASE_COLOURS[k], alpha=0.55, label=k) for k in seen]
    ax.plot(t, speed * 1000, color="k", lw=0.8)
    ax.set_ylabel("speed (mm/s)")
    ax.set_xlabel("t (s)")
    top = float(np.max(speed) * 1000) if len(speed) else 1.0
    g = ax.twinx()
    g.step(t, demo.gripper, where="post", color="C4", lw=1.0)
    g.set_ylim(-0.1, 3.0)
    g.set_yticks([0, 1])
    g.set_yticklabels(["open", "closed"])
    for s in result.spans[:-1]:
        ax.axvline(s.end, color="k", lw=1.4)
    for s in result.spans:
        ax.text(0.5 * (s.start + s.end), top * 1.02, s.primitive, fontsize=6, rotation=25, ha="center",
                va="bottom")
    if phases is not None and phases.timeline.option_points:
        for i in phases.timeline.option_points:
            ax.axvline(t[i], ymax=0.25, color="grey", ls=":", lw=1.0)
        handles.append(plt.Line2D([], [], color="grey", ls=":", lw=1.0,
                                  label="other reading of a fine onset (a cue may choose it)"))
    handles.append(plt.Line2D([], [], color="C4", lw=1.0, label="gripper (right axis)"))
    handles.append(plt.Line2D([], [], color="k", lw=1.4, label="learned boundary"))
    if truth:
        for z in truth.get("zones") or []:
            ax.axvspan(float(z["start"]), float(z["end"]), facecolor="none", edgecolor="C3", hatch="///", lw=0)
        for p in truth["primitives"][:-1]:
            ax.axvline(float(p["end"]), color="C3", ls="--", lw=1.0)
        handles.append(plt.Line2D([], [], color="C3", ls="--", label="true boundary (hatched: zone)"))
    for e in demo.events_of("cue"):
        ax.plot([e.t], [0], "D", color="C2", ms=5)
    handles.append(plt.Line2D([], [], marker="D", color="C2", ls="", label="vocal cue"))
    ax.set_ylim(0, top * 1.25)
    ax.set_title("Phases of the demonstration (contract), learned and true boundaries")
    ax.legend(handles=handles, loc="upper right", fontsize=6, ncol=3)
    return _save(fig, path)


def write_plots(result, directory, truth: dict | None = None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    demo = result.demo
    t = demo.t
    votes = result.votes
    written = [plot_phases(result, truth, out_dir / "phases.png")]
    events = [(demo.t[k.index], s.kind) for s in votes.signals if s.kind in ("gripper", "pour") for k in s.candidates]
    cues = [e.t for e in demo.events_of("cue")]

    fig, ax = plt.subplots(figsize=(11, 3.5))
    ax.plot(t, votes.context.msv * 1e6, lw=0.8, label="MSV (mm²/s², eq. 3-1)")
    ax.axhline(np.mean(votes.context.msv) * 1e6, color="grey", ls="--", lw=0.6, label="mean MSV (δ_MSV)")
    for x, kind in events:
        ax.plot([x], [0], "s", color="C3", ms=6)
    for x in cues:
        ax.plot([x], [0], "D", color="C2", ms=6)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("MSV")
    ax.set_title("MSV with gripper changes (squares) and vocal cues (diamonds)")
    ax.legend(loc="upper right", fontsize=8)
    written.append(_save(fig, out_dir / "msv.png"))

    fig, ax = plt.subplots(figsize=(11, 3.5))
    for s in votes.signals:
        if s.candidates:
            ax.plot(t, s.weight * s.vote, lw=0.8, label=f"w·v, {s.kind}")
    ax.plot(t, votes.total, color="k", lw=1.0, label="total vote v(t) (eq. 3-4)")
    sp = result.final.kept
    ax.plot(t[sp], votes.total[sp], "*", color="C3", ms=9, label="segmentation points")
    rm = result.final.removed
    ax.plot(t[rm], votes.total[rm], "*", color="C0", mfc="none", ms=11, label="removed false points")
    ax.axhline(result.final.points.threshold, color="grey", ls="--", lw=0.6, label="δ_T")
    ax.set_xlabel("t (s)")
    ax.set_title("Votes for segmentation")
    ax.legend(loc="upper right", fontsize=7)
    written.append(_save(fig, out_dir / "votes.png"))

    fig, axes = plt.subplots(6, 1, figsize=(11, 12), sharex=True)
    from scipy.spatial.transform import Rotation

    angles = np.degrees(np.unwrap(Rotation.from_quat(demo.quaternions).as_euler("xyz"), axis=0))
    gen = result.generalization
    labels = ["x (mm)", "y (mm)", "z (mm)", "α (deg)", "β (deg)", "γ (deg)"]
    for k, ax in enumerate(axes):
        series = demo.positions[:, k] * 1000 if k < 3 else angles[:, k - 3]
        ax.plot(t, series, lw=0.8, label="demonstrated")
        if gen is not None:
            gseries = gen.positions[:, k] * 1000 if k < 3 else np.degrees(
                np.unwrap(Rotation.from_quat(gen.quaternions).as_euler("xyz"), axis=0))[:, k - 3]
            ax.plot(gen.t, gseries, lw=0.8, label="generalized Γ_W")
        for s in result.spans[1:]:
            ax.axvline(s.start, color="C0", lw=0.6, ls=":")
        ax.set_ylabel(labels[k])
    for s in result.spans:
        axes[0].text(0.5 * (s.start + s.end), axes[0].get_ylim()[1], s.primitive, fontsize=6, rotation=20,
                     ha="center", va="bottom")
    axes[0].legend(loc="lower right", fontsize=7)
    axes[-1].set_xlabel("t (s)")
    written.append(_save(fig, out_dir / "trajectory.png"))

    if gen is not None and getattr(gen, "blending", None) is not None:
        fig, ax = plt.subplots(figsize=(11, 3))
        ax.plot(gen.t, gen.blending.lambda1, label="λ1 (eq. 3-17)")
        ax.plot(gen.t, gen.blending.lambda2, label="λ2 (eq. 3-21)")
        ax.set_xlabel("t (s)")
        ax.set_title("Blending weights")
        ax.legend(fontsize=8)
        written.append(_save(fig, out_dir / "blending.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
