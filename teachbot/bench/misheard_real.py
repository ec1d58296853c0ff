"""The misheard teacher through the real channel: every answer synthesized and recognized.

``python -m teachbot.bench.misheard_real [--runs N] [--task T] [--policy P] [--quick]`` runs the careful teacher of
``bench.misheard`` with each answer spoken by one of the speech benchmark's held-out voices (``asr.HELD_OUT_VOICES``,
flite and espeak-ng, taken in turn), at 130-200 wpm, with a microphone's noise floor or noise at 20 dB SNR
(``--noises``), written as a WAV file and recognized by the introduction stage's recognizer (PocketSphinx,
the stage grammar generated from the typed grammar) through the listener, as ``teachbot listen`` does. The
error rate is whatever the recognizer makes of these voices (it is not set); the figures are reported beside the
confusion channel's, for a handful of runs, because each utterance takes a second or more.

Prints one JSON object on stdout (progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
from pathlib import Path

from teachbot.bench.misheard import CarefulTeacher, Environment, Heard, KeyedDraws, confusion_model, run_once, summarize

MEASURED = """
``python -m teachbot.bench.misheard_real --runs 1 --policy always`` (2026-12-23 20:51-21:01 UTC, commit 8be57aa)
and ``--policy adaptive`` (21:07-21:22 UTC, commit 7661812: the margin bars), load ~10 on 2 shared cores; recognizer
as merged (thresholds by SNR, the yes/no evidence). Every answer spoken by the next held-out voice at 130-200 wpm,
noise floor or 20 dB SNR, recognized through the introduction grammar; the teacher misses nothing; one run each.

                 policy     utterances misheard   responses   x typed   tree right   stored errors
 Pour Liquid     always           58 %               50         3.1         yes            0
                 adaptive         59 %               41         4.1         yes            0
  --runs 2 (21:38-21:42 UTC, commit 5d05f46; run 1 repeats the above exactly):
                 always           61 %          57.5 (50, 65)    3.6        2 / 2            0
                 adaptive         62 %          50.5 (41, 60)    5.1        2 / 2            0
 Lay out Table   always           56 %              113         2.4         yes            0
                 adaptive         57 %               92         3.5         yes            0

At these voices the recognizer mishears more than half of the answers (most of them rejected: the confusion file's
held-out block has 147 rejections and 17 other meanings among 216 clips), far above the 5-20 % of the confusion
channel's rows: every tree still ends right, at 2.4 to 5.1 times the typed responses; the adaptive policy needs
12-19 % fewer responses than always (its x typed is higher because its typed count is lower). (Before the thresholds by SNR, commit ab9de50: 57.5 / 51.0 responses for
Pour Liquid over two runs, 109 / 93 for Lay out Table.)
"""

NOISES = ("floor", "snr20")


class RealChannel:
    """Each sentence synthesized by the next held-out voice and recognized through the introduction grammar."""

    def __init__(self, meaning, *, seed: int, noises=NOISES) -> None:
        from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE
        from teachbot.speech.evaluation import Experiment
        from teachbot.stages.machine import accepted_families

        self.exp = Experiment.build(min_score=DEFAULT_MIN_SCORE, stage_families=accepted_families(), per_stage=0,
                                    oog=0)
        self.exp.speech.set_stage("introduction")
        self.meaning = meaning
        self.noises = tuple(noises)
        self.rng = random.Random(f"real-{seed}")
        self.k = 0
        self.tmp = Path(tempfile.mkdtemp(prefix="teachbot-misheard-real-"))
        self.log: list[dict] = []

    def hear(self, sentence: str) -> Heard:
        from teachbot.bench.asr import HELD_OUT_VOICES, RATES_WPM, Clip, HeldOutCondition, _render
        from teachbot.hardware.audio.microphone import Listener, WavFileSource

        engine, voice = HELD_OUT_VOICES[self.k % len(HELD_OUT_VOICES)]
        cond = HeldOutCondition(engine, voice, self.rng.choice(RATES_WPM), self.rng.choice(self.noises), 16000, 1)
        path = self.tmp / "answer.wav"
        _render(Clip(sentence, "introduction", True, cond, "teacher"), path, seed=self.rng.randrange(1 << 30))
        self.k += 1
        gname = self.exp.speech.grammar_name("introduction")
        heard = Listener(self.exp.recognizer, main_grammar=gname).listen_once(WavFileSource(path))
        # as the app hears it: a "yes" or "no" without the evidence the speech input asks for is not taken
        rec = self.exp.speech.understand(heard.recognition).recognition if heard is not None else None
        text = rec.text if rec is not None else None
        score = rec.score if rec is not None and math.isfinite(rec.score) else None
        threshold = rec.threshold if rec is not None and rec.threshold is not None else None
        margin = score - threshold if score is not None and threshold is not None else None
        misheard = text is None or self.meaning(text) != self.meaning(sentence)
        self.log.append({"said": sentence, "heard": text, "score": score, "margin": margin, "condition": cond.label})
        return Heard(text, score, misheard, margin)

    def close(self) -> None:
        import shutil

        shutil.rmtree(self.tmp, ignore_errors=True)


def measure(tasks, policies, runs: int, *, miss_rate: float = 0.0, max_turns: int | None = None,
            noises=NOISES, progress=None) -> dict:
    from teachbot.bench import misheard
    from teachbot.bench.dialogue import DATA, count_responses

    env = Environment.build()
    try:
        model = confusion_model(env)
        out: dict = {"channel": "real", "runs": runs, "miss_rate": miss_rate, "noises": list(noises),
                     "turn_seconds": misheard.TURN_S, "tasks": {}}
        for task in tasks:
            structure = json.loads((DATA / f"{task}.json").read_text(encoding="utf-8"))
            out["tasks"][task] = {}
            for policy in policies:
                typed = count_responses(structure, policy)["responses"]
                results, misheard_share = [], []
                for seed in range(runs):
                    channel = RealChannel(model.meaning, seed=seed, noises=noises)
                    try:
                        teacher = CarefulTeacher(structure, miss_rate, KeyedDraws(f"teacher-real-{task}-{seed}"))
                        results.append(run_once(env, structure, policy, channel.hear, teacher, max_turns=max_turns))
                        misheard_share.append(sum(h["heard"] is None or model.meaning(h["heard"]) != model.meaning(h["said"])
                                                  for h in channel.log) / max(1, len(channel.log)))
                    finally:
                        channel.close()
                    if progress:
                        progress(f"misheard real {task} {policy} run {seed + 1}/{runs}: {results[-1]}")
                cell = summarize(results, typed)
                cell["measured_utterance_error_rate"] = sum(misheard_share) / len(misheard_share)
                out["tasks"][task][policy] = cell
        return out
    finally:
        env.close()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m teachbot.bench.misheard_real", description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--task", action="append", choices=("lay_out_table", "pour_liquid"))
    parser.add_argument("--policy", action="append", choices=("always", "adaptive"))
    parser.add_argument("--miss", type=float, default=0.0, help="share of wrong read-backs the teacher misses")
    parser.add_argument("--noises", default=",".join(NOISES), help="floor, snr20, snr10 (comma-separated)")
    parser.add_argument("--quick", action="store_true", help="one Pour Liquid run, adaptive, at most 6 answers")
    args = parser.parse_args(argv)
    tasks = args.task or ["pour_liquid", "lay_out_table"]
    policies = args.policy or ["always", "adaptive"]
    runs, max_turns = args.runs, None
    if args.quick:
        tasks, policies, runs, max_turns = ["pour_liquid"], ["adaptive"], 1, 6
    result = measure(tasks, policies, runs, miss_rate=args.miss, max_turns=max_turns,
                     noises=tuple(args.noises.split(",")), progress=lambda m: print(m, file=sys.stderr, flush=True))
    result["quick"] = args.quick
    sys.stdout.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
