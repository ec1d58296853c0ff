"""Calibrate the overheard-speech rule: how much loud speech outside a hypothesis' words one speaker leaves.

Run ``python -m teachbot.bench.asr_overheard [--quick] [--json]``. With the rule off
(``PocketSphinxConfig.max_speech_outside_words`` ``None``) and every other setting as shipped, it recognizes
calibration material only:

- the calibration sweep's clips (``evaluation.CORPUS`` and ``OUT_OF_GRAMMAR``, spoken by
  ``evaluation.CALIBRATION_VOICES`` at the noise floor, 20 dB and 10 dB SNR), one speaker each;
- ten minutes of calibration babble (``asr.CALIBRATION_BABBLE_TALKERS``: three espeak-ng talkers at once saying
  the calibration's out-of-grammar sentences), through every stage's grammar in turn, as ``teachbot bench asr``
  hears its babble.

It prints ``Recognition.speech_outside_words`` of every in-grammar clip taken for its own intent, and of every
babble utterance taken for an intent (a false one), and the threshold ``choose`` puts between them. The held-out
babble of ``teachbot bench asr`` (other talkers, flite among them, and other sentences) is not looked at.
``MEASURED`` is the run behind ``pocketsphinx_engine.DEFAULT_MAX_SPEECH_OUTSIDE_WORDS``.
"""

from __future__ import annotations

import argparse
import json
import math

MEASURED = """
2026-12-24, ``python -m teachbot.bench.asr_overheard`` on main after the listener's fix for talk that goes on
past ``max_utterance_s`` (load ~2 on 2 cores): 522 calibration clips (57 in-grammar sentences and 30
out-of-grammar, 2 voices, 3 noises) and ten minutes of calibration babble (113 utterances cut by the endpointer,
18 taken for an intent with the rule off).

 speech outside the words     in-grammar clips heard right (of 114 each)      babble taken for an intent
 floor / 20 dB / 10 dB        101 / 98 / 62, largest 0.000 / 0.000 / 0.0047   18: one 0.000, the rest 0.0315-0.306

One speaker's sentence leaves no loud frame outside its words at the floor and 20 dB and a few at 10 dB (the
noise's swells); babble taken for a command mostly leaves 3-31 % of its frames as speech the hypothesis calls
filler. One of the 18 leaves none (its words cover every loud frame): this rule cannot refuse it. ``choose``: the
geometric mean of 0.0047 and 0.0315, 0.0122; ``pocketsphinx_engine.DEFAULT_MAX_SPEECH_OUTSIDE_WORDS`` is 0.012.
(The first run, before the listener's fix and with the quiet condition's threshold at -0.0031: 97 / 98 / 62 clips
with the same largest shares, 150 babble utterances, 16 false intents, 0.0315 the smallest: the same choice.)
"""


def choose(right: list[float], false: list[float]) -> float | None:
    """The threshold between the largest share of one speaker's correctly heard clips (``right``) and the smallest
    share of babble taken for an intent (``false``) above it: their geometric mean (the right end at least 0.001).
    Babble that leaves no more than one speaker does cannot be refused by this rule without refusing the speaker,
    so it does not move the threshold. ``None`` when no babble share lies above the speaker's."""
    if not right:
        return None
    top = max(max(right), 0.001)
    above = [v for v in false if v > top]
    if not above:
        return None
    return math.sqrt(top * min(above))


def measure(quick: bool = False) -> dict:
    from teachbot.bench.asr import _long_stream
    from teachbot.bench.asr_calibration import by_noise
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE, PocketSphinxConfig
    from teachbot.speech.evaluation import CALIBRATION_VOICES, Condition, Experiment, stderr_progress
    from teachbot.stages.machine import accepted_families

    config = PocketSphinxConfig(min_score=DEFAULT_MIN_SCORE, max_speech_outside_words=None)
    cal = Experiment.build(config=config, stage_families=accepted_families(), per_stage=1 if quick else None,
                           oog=1 if quick else None)
    noises = ("floor", "snr10") if quick else ("floor", "snr20", "snr10")
    voices = CALIBRATION_VOICES[:1] if quick else CALIBRATION_VOICES
    trials = cal.run([Condition(v, n) for v in voices for n in noises], progress=stderr_progress)
    right = {noise: [t.recognition.speech_outside_words for t in group
                     if t.in_grammar and t.recognition.text is not None
                     and t.recognition.speech_outside_words is not None
                     and cal.intent(t.recognition.text) == cal.intent(t.sentence)]
             for noise, group in by_noise(trials).items()}
    babble = _long_stream(cal, "calibration_babble", 20.0 if quick else 600.0, stderr_progress, keep_all=True)
    false = [f["speech_outside_words"] for f in babble["false"] if f["speech_outside_words"] is not None]
    every = [v for values in right.values() for v in values]
    return {"right": {n: {"n": len(v), "largest": max(v, default=None)} for n, v in right.items()},
            "babble": {"utterances": babble["utterances"], "false_intents": babble["false_intents"],
                       "smallest": min(false, default=None), "values": sorted(round(v, 4) for v in false)},
            "chosen": choose(every, false), "quick": quick}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one voice, two noises, one sentence a stage, 20 s")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = measure(args.quick)
    if args.json:
        print(json.dumps(result))
        return 0
    for noise, r in result["right"].items():
        largest = "-" if r["largest"] is None else f"{r['largest']:.3f}"
        print(f"{noise:>6}: {r['n']} in-grammar clips heard right, largest share of speech outside the words "
              f"{largest}")
    b = result["babble"]
    smallest = "-" if b["smallest"] is None else f"{b['smallest']:.3f}"
    print(f"babble: {b['false_intents']} of {b['utterances']} utterances taken for an intent, smallest share "
          f"{smallest}")
    chosen = result["chosen"]
    print("chosen: " + ("none (no babble taken for an intent leaves more than the speaker does)" if chosen is None
                        else f"{chosen:.4f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
