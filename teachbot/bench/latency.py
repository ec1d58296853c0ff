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


def measure(args) -> dict:
    from teachbot.app import build_manager, open_knowledge_base

    times: list[float] = []
    for round_ in range(5):
        print(f"latency: round {round_ + 1} of 5", file=sys.stderr)
        kb = open_knowledge_base(":memory:")
        manager = build_manager(kb)
        for line in ["hi robot", "i would like to teach you a task", "it is ready", "yes"] + BACKGROUND + INTRODUCTION:
            start = time.perf_counter()
            reply = manager.handle_text(line)
            times.append((time.perf_counter() - start) * 1000.0)
            assert reply.utterances
        kb.close()
    times.sort()
    return {
        "reply_ms": round(statistics.median(times), 2),
        "reply_ms_p90": round(times[int(0.9 * (len(times) - 1))], 2),
        "reply_ms_max": round(times[-1], 2),
        "utterances": len(times),
        # Practice feedback needs the practice stage (not built yet): nothing is measured, so nothing is claimed.
        "feedback_control_periods": None,
    }


def report(result: dict) -> str:
    fb = result["feedback_control_periods"]
    return "\n".join([
        f"typed utterance -> reply: median {result['reply_ms']} ms, p90 {result['reply_ms_p90']} ms, "
        f"max {result['reply_ms_max']} ms over {result['utterances']} utterances (target <= 50 ms)",
        "practice feedback -> offset applied: " + ("not measured yet (the practice stage is not built)" if fb is None
                                                   else f"{fb} control periods (target <= 1)"),
    ])
