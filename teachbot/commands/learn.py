"""`teachbot learn DEMO --task TASK [--json] [--plot DIR]`: offline learning of a demonstration.

This module is the glue between the grammar (subtask names → slots) and the
learner, which never imports the grammar itself.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from teachbot.errors import FormatError, TeachbotError
from teachbot.learning.task import Slots, TaskStructure, task_from_dict

_TASKS_DIR = Path(__file__).resolve().parent.parent / "data" / "tasks"


def slots_from_name(name: str) -> Slots | None:
    """The learner's Slots of a subtask name, through ``teachbot.grammar.parse_name``."""
    from teachbot.grammar import parse_name

    parsed = parse_name(name)
    if parsed is None:
        return None
    return Slots(action=parsed.action, dir_prep=parsed.dir_prep, modifier=parsed.modifier,
                 object=parsed.object, source=parsed.source, target=parsed.target)


def _slots_from_dict(raw: dict | None) -> Slots | None:
    if not raw or not any(raw.values()):
        return None
    return Slots(**{k: raw.get(k) for k in ("action", "dir_prep", "modifier", "object", "source", "target")})


def _task_from_knowledge_base(name: str, db) -> TaskStructure | None:
    """The task called ``name`` in the knowledge base, with the slots stored there."""
    try:
        from teachbot.app import open_knowledge_base
    except ImportError:
        return None
    kb = open_knowledge_base(db)
    try:
        record = kb.find_task(name)
        if record is None:
            return None
        data = {"format": "teachbot-task/1", **record.root.to_structure(with_slots=True)}
    finally:
        kb.close()
    stored: dict[str, Slots | None] = {}

    def collect(node: dict) -> None:
        stored[" ".join(node["name"].split())] = _slots_from_dict(node.get("slots"))
        for child in node.get("children", []):
            collect(child)

    collect(data)
    return task_from_dict(data, lambda n: stored.get(n) or slots_from_name(n), f"knowledge base task '{name}'")


def load_task(spec: str, db=None) -> TaskStructure:
    """A task from a `teachbot-task/1` file, a bundled task structure, or the knowledge base."""
    path = Path(spec)
    if not path.is_file():
        key = "_".join(spec.lower().split())
        candidate = _TASKS_DIR / f"{key.removesuffix('.json')}.json"
        if not candidate.is_file():
            task = _task_from_knowledge_base(" ".join(spec.split()), db) if not spec.endswith(".json") else None
            if task is not None:
                return task
            known = ", ".join(sorted(p.stem.replace("_", " ") for p in _TASKS_DIR.glob("*.json")))
            raise TeachbotError(f"cannot find the task '{spec}': give a teachbot-task/1 file, a task of the "
                                f"knowledge base or one of: {known}.")
        path = candidate
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise FormatError(path, "format", "cannot be read: the file is not UTF-8 text (a teachbot-task/1 "
                                          "structure is a JSON file)") from None
    except json.JSONDecodeError as exc:
        raise FormatError(path, "format", f"cannot be read: the file is not valid JSON ({exc.msg})") from None
    return task_from_dict(data, slots_from_name, path)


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
    task = load_task(args.task, getattr(args, "db", None))
    steps = step_recordings(getattr(args, "step", None) or ())
    try:
        result = Learner().learn(demo, task, steps=steps)
    except ValueError as exc:  # a step names a subtask the task does not have
        raise TeachbotError(f"{exc}.") from None
    if getattr(args, "plot", None):
        for path in write_plots(result, args.plot):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        sys.stdout.write(json.dumps(result.to_json()) + "\n")
    else:
        print(describe_result(result))
    return 0 if result.success else 1


# --------------------------------------------------------------------------- plots
# PNG figures like the reference's Figs 6-2 (MSV), 6-3 (votes), 6-4 (trajectory with
# subtask boundaries) and 6-5 (blending weights); matplotlib is imported only here.

def write_plots(result, directory) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    demo = result.demo
    t = demo.t
    votes = result.votes
    written = []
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
