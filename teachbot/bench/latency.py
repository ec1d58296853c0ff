"""`teachbot bench latency`: typed utterance → robot reply, and practice feedback → offset applied.

The reply time is measured through the same path as the REPL (parse, stage,
knowledge base write, wording) over a whole introduction and a background check.
"""

from __future__ import annotations

import statistics
import sys
import time

BACKGROUND = ["what objects do you know about", "tell me your knowledge about knife", "tell me its color",
              "its typical staying places is table", "switch to tasks", "tell me your knowledge about pour juice",
              "how many subtasks does it have", "go to the next teaching and learning stage"]
INTRODUCTION = ["the task name is pour liquid", "yes", "it has three steps", "yes",
                "the subtask name is pick up bottle", "it is a primitive subtask and the hand action is close gripper",
                "the subtask name is move this bottle to cup", "it is a primitive subtask", "yes",
                "the subtask name is place this bottle onto table", "it is a primitive subtask", "yes"]


FEEDBACK = ["move more right", "move more right", "turn more up", "move faster", "move more forward", "roll more left",
            "move slower", "move more down", "tilt more down", "move more left"]


def _feedback_latency() -> dict:
    """Practice feedback → offset applied: Lay out Table is taught by teleoperation in the simulator
    (the demonstration transcript), practised at half speed, and corrected ten times; after each
    correction the simulation steps one control period at a time until the performer commands
    from the refined path."""
    import tempfile
    from pathlib import Path

    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.dialogue.transcript import play_teacher_side

    transcript = Path(__file__).resolve().parents[2] / "transcripts" / "demonstration_lay_out_table.transcript"
    with tempfile.TemporaryDirectory(prefix="teachbot-latency-") as tmp:
        manager = build_manager(open_knowledge_base(Path(tmp) / "kb.sqlite"), {"scene": "lay_out_table_demo"})
        try:
            print("latency: teaching Lay out Table in the simulator ...", file=sys.stderr)
            play_teacher_side(manager, transcript)
            while manager.current == "learning":
                manager.handle_text("yes")
            # the teacher lays the objects out again (the demonstration left them on the mat)
            manager.set_option("scene", "lay_out_table_demo")
            manager.handle_text("it is ready")
            perf = manager.robot.performer
            if not perf.running:
                return {"periods": None, "reply_ms": None}
            cell = manager.robot.sim.workcell
            periods, replies = [], []
            for text in FEEDBACK:
                manager.wait("1.5")
                if not perf.running:
                    break
                start = time.perf_counter()
                manager.handle_text(text)
                replies.append((time.perf_counter() - start) * 1000.0)
                wanted, n = perf.path_version, 0
                while perf.applied_version < wanted and n < 100:
                    cell.step_period()
                    n += 1
                periods.append(n)
            manager.handle_text("stop")
            return {"periods": periods, "reply_ms": replies, "period_s": cell.control_period}
        finally:
            manager.close()


def measure(args) -> dict:
    from teachbot.app import build_manager, open_knowledge_base

    quick = bool(getattr(args, "quick", False))  # a few seconds: one round of typed turns, no practice run
    rounds = 1 if quick else 5
    times: list[float] = []
    for round_ in range(rounds):
        print(f"latency: round {round_ + 1} of {rounds}", file=sys.stderr)
        kb = open_knowledge_base(":memory:")
        manager = build_manager(kb)
        for line in ["hi robot", "i would like to teach you a task", "it is ready", "yes"] + BACKGROUND + INTRODUCTION:
            start = time.perf_counter()
            reply = manager.handle_text(line)
            times.append((time.perf_counter() - start) * 1000.0)
            assert reply.utterances
        kb.close()
    times.sort()
    fb = {} if quick else _feedback_latency()
    periods = fb.get("periods") or []
    return {
        "reply_ms": round(statistics.median(times), 2),
        "reply_ms_p90": round(times[int(0.9 * (len(times) - 1))], 2),
        "reply_ms_max": round(times[-1], 2),
        "utterances": len(times),
        # the worst case over the corrections: 1 = applied in the very next control period
        "feedback_control_periods": max(periods) if periods else None,
        "feedback_corrections": len(periods),
        "feedback_reply_ms": round(statistics.median(fb["reply_ms"]), 2) if fb.get("reply_ms") else None,
        "control_period_s": fb.get("period_s"),
    }


def report(result: dict) -> str:
    fb = result["feedback_control_periods"]
    return "\n".join([
        f"typed utterance -> reply: median {result['reply_ms']} ms, p90 {result['reply_ms_p90']} ms, "
        f"max {result['reply_ms_max']} ms over {result['utterances']} utterances (target <= 50 ms)",
        "practice feedback -> offset applied: " + (
            "not measured (the practice run did not start)" if fb is None else
            f"at most {fb} control period(s) of {result['control_period_s'] * 1000:.0f} ms over "
            f"{result['feedback_corrections']} corrections, reply median {result['feedback_reply_ms']} ms "
            "(target <= 1 period; reference: 'in the next sampling period')"),
    ])
