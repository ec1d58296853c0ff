"""Calibrate the PocketSphinx rejection threshold (ln score per frame) with a measured sweep.

Run ``python -m teachbot.hardware.audio.calibrate [--quick]``: it synthesizes the
evaluation corpus (in-grammar sentences of every stage and out-of-grammar
sentences) with several espeak-ng voices and rates, with a noise floor and at
20 dB SNR, recognizes them through each stage's grammar without a threshold,
and prints intent accuracy, sentence accuracy and rejection for a range of
thresholds. The chosen threshold is the one with the best rejection that costs
the best balanced rate (see ``choose``); it goes into
``pocketsphinx_engine.DEFAULT_MIN_SCORE``.

The score is ln(acoustic score) per 10 ms frame of the recognized words minus
the same for a free phone loop decoded alongside (``PocketSphinxConfig.phone_loop``).
``CALIBRATION`` below is the run behind the default.
"""

from __future__ import annotations

import argparse
import json
import sys

from teachbot.hardware.audio.evaluation import CALIBRATION_VOICES, VOICES, Condition, Experiment, stderr_progress, \
    sweep

CALIBRATION = """
python -m teachbot.hardware.audio.calibrate --quick   (2026-12-14, 344 clips: voices en-us@150 and en-gb@165,
each with a -60 dBFS noise floor and with 20 dB SNR noise; 56 in-grammar sentences through their stage's
grammar, 30 out-of-grammar sentences spread over the stages)

 threshold  intent  sentence  oog rej
      none   0.835     0.772    0.508
   -0.0030   0.638     0.585    0.975
   -0.0034   0.701     0.643    0.950
   -0.0036   0.719     0.661    0.925
   -0.0038   0.759     0.696    0.892   <- chosen (best intent + rejection, ties to intent)
   -0.0040   0.777     0.714    0.817
   -0.0044   0.804     0.741    0.775
   -0.0050   0.812     0.750    0.650
   -0.0060   0.826     0.763    0.533

The same sweep on the raw score (ln score per frame, no phone loop; three voices) gave at best
0.765 / 0.872 (-0.0044) and 0.839 / 0.489 (-0.0060): the phone loop separates the two a little better.
"""

THRESHOLDS = tuple(round(-0.0010 - 0.0002 * k, 4) for k in range(0, 31))  # -0.0010 … -0.0070


def choose(rows: list[dict[str, float]]) -> dict[str, float]:
    """The threshold with the best balanced rate (intent accuracy + out-of-grammar rejection).

    Balanced because both errors cost: a false reject makes the robot ask again, a false accept makes it act
    on words nobody said. Rates equal to the point (differences below that are noise at a few hundred clips) go
    to the higher intent accuracy.
    """
    return max(rows[1:], key=lambda r: (round(r["intent_accuracy"] + r["oog_rejection"], 2), r["intent_accuracy"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two voices (four conditions) instead of six (twelve)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    voices = CALIBRATION_VOICES if args.quick else VOICES
    conditions = [Condition(v, n) for v in voices for n in ("floor", "snr20")]
    exp = Experiment.build(min_score=None)
    trials = exp.run(conditions, progress=stderr_progress)
    rows = sweep(trials, exp.intent, THRESHOLDS)
    best = choose(rows)
    if args.json:
        print(json.dumps({"rows": rows, "chosen": best}))
    else:
        print(f"{'threshold':>10} {'intent':>7} {'sentence':>8} {'oog rej':>7}")
        for r in rows:
            print(f"{r['threshold']:>10.4f} {r['intent_accuracy']:>7.3f} {r['sentence_accuracy']:>8.3f} "
                  f"{r['oog_rejection']:>7.3f}")
        print(f"chosen: {best['threshold']:.4f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
