"""Calibrate the PocketSphinx rejection thresholds (ln score per frame) with a measured sweep.

Run ``python -m teachbot.bench.asr_calibration [--quick]``: it synthesizes the
evaluation corpus (in-grammar sentences of every stage and out-of-grammar
sentences) with several espeak-ng voices and rates, with a noise floor and at
20 dB SNR, recognizes them through each stage's grammar without a threshold,
and prints intent accuracy, sentence accuracy and rejection for a range of
thresholds, and for pairs of thresholds: one for every hypothesis, a stricter
one for a contested hypothesis (the N-best list holds another word sequence,
``Recognition.contested``). The chosen pair is the most accurate one that still
rejects 90 % of out-of-grammar speech with every voice (see ``choose``); it goes into
``pocketsphinx_engine.DEFAULT_MIN_SCORE`` and ``DEFAULT_MIN_SCORE_CONTESTED``.

The score is ln(acoustic score) per 10 ms frame of the whole path: the words and the
silences and fillers before, between and after them (``PocketSphinxConfig.score_span``).
``CALIBRATION`` below is the run behind the default.
"""

from __future__ import annotations

import argparse
import statistics
import json
import sys

from teachbot.speech.evaluation import CALIBRATION_VOICES, VOICES, Condition, Experiment, stderr_progress, \
    sweep

CHOSEN_SCORE = -0.0031
"""The threshold the latest sweep chose (``choose``), as ``pocketsphinx_engine.DEFAULT_MIN_SCORE`` took it."""

CALIBRATION = """
The phone loop again (2026-12-24, ``python -m teachbot.bench.asr_calibration --quick --noises floor,snr20,snr10
[--phone-loop]``, the calibration voices only, 522 clips, load ~2 on 2 cores): the same decodes scored both ways
(the grammar's hypotheses are identical with and without the loop), the threshold per noise condition that
rejects 95 % of the out-of-grammar clips:

 intent at 95 % rejection / AUC (correct hypotheses against out-of-grammar ones)
                                                     floor          20 dB          10 dB
   plain score (ln per frame over the whole path)    0.868 / 0.971  0.860 / 0.992  0.614 / 0.927
   against the phone loop (the score minus it)       0.781 / 0.952  0.816 / 0.973  0.465 / 0.878
   both, each its own threshold (best pair of grid)  0.877          0.860          0.596

So the loop separates worse in every condition, on these stage grammars (the fifth run's 0.544 against 0.478 was
measured on floor and 10 dB together, before the thresholds by SNR); with both scores nothing is gained beyond one
clip of a grid search. Not taken, and no held-out clip was decoded for it.

More calibration voices (the same day, all six espeak-ng voices of ``evaluation.VOICES`` at floor, 20 and 10 dB,
1566 clips): would thresholds chosen on more voices pass more of the held-out voices' speech, which scores lower
than the calibration voices'? They barely move, and at 10 dB the wrong way: anchors (13.2, -0.0017), (23.7,
-0.0031), (33.1, -0.0033) against the two voices' (13.4, -0.0018), (23.8, -0.0031), (33.3, -0.0031). The voices
whose speech scores lower say out-of-grammar sentences that score lower too. Not taken.

Fifth run (2026-12-23, the calibration voices en-us@150 and en-gb@165 as ``--quick --noises floor,snr20,snr10``:
522 clips, 57 in-grammar sentences of ``evaluation.CORPUS`` and 30 out-of-grammar, load ~9 on 2 cores), the stage
grammars of the 180-action vocabulary. The utterance's SNR as the recognizer measures it (``Recognition.snr_db``)
tells the three conditions apart (5th-95th percentiles 31.5-34.5, 22.9-24.2, 11.6-14.2 dB) and the scores move
with it, so one threshold cannot serve all three:

 one threshold (``DEFAULT_MIN_SCORE`` -0.0031)    floor 0.851 / 0.950   20 dB 0.860 / 0.950   10 dB 0.737 / 0.300
 best single threshold for 95 % over all clips   0.503 intent (-0.0021)
 thresholds by SNR (``choose_by_snr``, 95 %)     floor 0.851 / 0.950   20 dB 0.860 / 0.950   10 dB 0.553 / 0.950
   anchors (13.4 dB, -0.0018), (23.8, -0.0031), (33.3, -0.0031); all clips 0.754 / 0.950
 (asking 95 % of every voice: anchors -0.0016 / -0.0026 / -0.0027, 0.626 / 0.972; not taken)

Measured on the same material, not taken: PocketSphinx's ``remove_noise`` (floor and 10 dB: every figure the same
to four places), the phone loop of ``PocketSphinxConfig.phone_loop`` (best intent at 95 % over floor and 10 dB
0.544 against 0.478 for the plain score, but real-time factor 0.70 against 0.31: over the target), the Wiener
suppressor of ``denoise.py`` (10 dB without threshold 0.737 -> 0.693 intent, rejection at -0.0031 0.35 -> 0.62),
the word insertion penalty ``wip`` (floor only, best intent at 90 % / 95 % rejection: PocketSphinx's 0.65
0.886 / 0.842, 0.1 0.904 / 0.860, 0.02 0.877 / 0.833; but 0.1 over the three conditions with its own thresholds by
SNR, -0.0019 / -0.0033 / -0.0034: 0.728 / 0.950, floor 0.860, 20 dB 0.825, 10 dB 0.500, under the 0.754 of 0.65).

Fourth run (2026-12-23, ``--quick``: the calibration voices en-us@150 and en-gb@165, noise floor and 20 dB SNR,
348 clips: 57 in-grammar sentences of ``evaluation.CORPUS``, 30 out-of-grammar; load ~8 on 2 cores), with the
stage grammars generated from the typed Lark grammar (every typed wording of the families each stage takes;
``phrases.CANONICAL`` is gone), searched as minimal deterministic word graphs, word-exit beam 1e-34, the initial
cepstral mean ``pocketsphinx_engine.CMN_INIT`` (taken from the same voices):

 threshold  intent sentence oog rej  worst voice's rej
      -inf   0.943    0.851   0.408   0.367
   -0.0027   0.811    0.732   0.967   0.950
   -0.0029   0.886    0.798   0.958   0.933
   -0.0031   0.921    0.829   0.942   0.900   <- chosen
   -0.0033   0.925    0.833   0.900   0.833
   -0.0035   0.939    0.846   0.842   0.783

(Before ``CMN_INIT``, the same sweep: 0.934 / 0.408 without threshold, 0.912 / 0.942 at -0.0031, chosen too.)
The lenient grammar costs: the best intent accuracy rejecting 90 % of every voice's out-of-grammar speech is
0.912 (0.966 with the hand-written strict grammars of the third run), and sentence accuracy is far under intent
accuracy (another wording of the same intent is heard: "tell me its name" as "tell me the name").

Third run (2026-12-17, load ~5 on 2 cores; the same ``Experiment``, six voices, noise floor and 20 dB SNR, 1044
clips: 57 in-grammar sentences, 30 out-of-grammar), with this session's changes: the score over the whole path
(``PocketSphinxConfig.score_span="utterance"``), word-exit beam 1e-40, silence probability 5e-4, accent variants
from espeak-ng's en-gb and en-us-nyc (``pocketsphinx_engine.ACCENT_VOICES``):

 threshold  intent sentence oog rej  worst voice's rej
      -inf   0.972    0.971   0.392
   -0.0027   0.953    0.953   0.975
   -0.0028   0.963    0.963   0.961
   -0.0029   0.966    0.965   0.956   0.933   <- chosen
   -0.0030   0.966    0.965   0.944   0.917
   -0.0031   0.966    0.965   0.925   0.883
   -0.0032   0.969    0.968   0.922   0.883
   -0.0033   0.971    0.969   0.914   0.867   (the best intent with 90 % over all voices together)
   -0.0034   0.971    0.969   0.894
   -0.0036   0.971    0.969   0.844
   -0.0040   0.972    0.971   0.667

``choose`` now asks 90 % of every voice (en-us@150 rejects least: 0.867 at -0.0033), which costs half a point of
intent here. No contested threshold did better than the single one (best pair -0.0033 / -0.0034: 0.971 / 0.914, as
-0.0033 alone), so ``DEFAULT_MIN_SCORE_CONTESTED`` is off.

What the utterance score changed: out-of-grammar speech decoded through a strict grammar leaves what its short
sentence cannot explain to pauses inside and after it ("where did i put my keys" -> "what can i <sil> say", the
pause 0.46 s long and scoring -0.005 per frame where true silence scores -0.0005), and the words' own score never
saw those frames. On the second run's recognitions (offline): words only 0.930 / 0.900 at its best threshold,
whole path 0.942 / 0.900 and 0.936 / 0.933. The misrecognitions left (19 of 684): "pour liquid" heard as "pull
liquid" / "pull in plate" (8: espeak-ng's pour with liquid fits P UH L + L better than any pour pronunciation,
and a JSGF weight for known names changed nothing below a ratio of 1e10), "third/first subtask" as "fifth" (3),
no hypothesis for short or noisy sentences (5: "no", "stop", "first step", "next step", "what objects do you know
about"), "grasp knife" as "approach knife", "roll right" as "turn more right".

``teachbot bench asr`` with -0.0029 (four voices, 696 clips, load ~7.7): intent 0.952 (was 0.906), sentence
0.952, rejection 0.958 (was 0.904), RTF 0.114, last sample -> text 1.9 ms, end of speech -> text 371 ms; on the
held-out voices (en-us@140, en-gb-scotland@175, 348 clips): intent 0.943 (was 0.917), rejection 0.950 (was 0.867).
Bench errors left (22 of 456): en-us+f3@170 "first/third subtask" as "fifth" (4), "pour liquid" (6 over three
voices), en-gb-x-rp@200 correct but under the threshold (4: "hello robot" twice, "no i do not", "what do you
know about knife"), no hypothesis or no speech found (5), "grasp knife" as "approach knife" (2), "roll right" as
"turn more right".

Measured and left out this time: a phone insertion penalty (``pip`` 0.1: intent 0.959 -> 0.937; 0.01: 0.794),
``topn`` 32 (0.959 -> 0.961, decoding ~30 % slower), ``remove_noise`` (no change at all).

python -m teachbot.bench.asr_calibration   (2026-12-14, second run, load ~5 on 2 cores; 1044 clips: the six
voices of ``evaluation.VOICES``, noise floor and 20 dB SNR; 57 in-grammar sentences (the corpus now has "the third
subtask is place fork onto placemat"), 30 out-of-grammar; with this session's changes: the variant "first" TH ER S T
(``pronounce.VARIANTS``), ``topn`` 16, endpointer ratio 0.7, ``<task_name>`` for the next subtask and segments)

One threshold for every hypothesis:
 threshold  intent sentence oog rej
      -inf   0.943    0.940   0.500
   -0.0032   0.879    0.879   0.939
   -0.0034   0.901    0.901   0.936
   -0.0036   0.909    0.909   0.922
   -0.0038   0.923    0.921   0.903
   -0.0040   0.936    0.933   0.872
   -0.0044   0.942    0.939   0.794
   -0.0050   0.942    0.939   0.669

Two thresholds (best pairs rejecting at least 90 %):
 threshold  contested  intent sentence oog rej
   -0.0040    -0.0036   0.927    0.924   0.900   <- chosen (DEFAULT_MIN_SCORE_CONTESTED was -0.0038: 0.931 / 0.889)
   -0.0040    -0.0034   0.924    0.921   0.903
   -0.0038    -0.0038   0.923    0.921   0.903

No margin is left on the rejection (0.900 exactly): what false accepts remain score as high as correct sentences
("what is the weather like today" -> "what can i say", "this coffee is too hot" -> "stop the robot", "how old are
you" -> "hello robot" at -0.0022 to -0.0032), so a threshold only trades accuracy for rejection.

``teachbot bench asr`` with this pair (four voices, 696 clips, load ~4): intent 0.906, rejection 0.904; on the
held-out voices (en-us@140, en-gb-scotland@175, 348 clips, ``evaluation.HELD_OUT_VOICES``): intent 0.917,
rejection 0.867 -- under the 90 % target on voices the sweep did not see.

The first run (before this session's changes), kept for comparison:

python -m teachbot.bench.asr_calibration   (2026-12-14, load ~3 on 2 cores; 1032 clips: the six voices of
``evaluation.VOICES`` (en-us@150, en-us@185, en-gb@165, en-us+f3@170, en-gb-x-rp@200, en-us-nyc@160), each with
a -50 dBFS noise floor (``signal.MIC_FLOOR_DBFS``) and with 20 dB SNR noise; 56 in-grammar sentences
through their stage's strict grammar (``phrases.py``), 30 out-of-grammar sentences spread over the stages;
plain score, no phone loop)

One threshold for every hypothesis:
 threshold  intent sentence oog rej
      -inf   0.921    0.915   0.536
   -0.0030   0.783    0.783   0.975
   -0.0034   0.848    0.848   0.942
   -0.0036   0.872    0.872   0.933
   -0.0038   0.890    0.888   0.925   <- the previous default
   -0.0040   0.905    0.899   0.889
   -0.0042   0.906    0.900   0.869
   -0.0046   0.915    0.909   0.783
   -0.0050   0.920    0.914   0.708
   -0.0060   0.921    0.915   0.569

Two thresholds, the second for a contested hypothesis (best pairs rejecting at least 90 %):
 threshold  contested  intent sentence oog rej
   -0.0040    -0.0038   0.902    0.896   0.906   <- chosen
   -0.0040    -0.0036   0.897    0.891   0.911
   -0.0042    -0.0036   0.897    0.891   0.900
   -0.0040    -0.0034   0.891    0.885   0.917
   -0.0038    -0.0038   0.890    0.888   0.925

A correct hypothesis rarely has another word sequence among its first ten N-best entries (~10 % on the bench
voices), a misrecognition or a false accept often does (~60 % / ~45 %), so a contested hypothesis may need a
higher score while an uncontested one passes a lower one: +1.2 points of intent accuracy at 90.6 % rejection.
The rejection margin is thin (0.906): rerun this sweep when grammars or the corpus change.
``teachbot bench asr`` (four voices, 688 clips, load ~1.5): intent 0.875 -> 0.886, rejection 0.925 -> 0.917;
on voices neither sweep uses (en-us@140, en-gb-scotland@175, 344 clips): intent 0.875 -> 0.880, rejection
0.892 -> 0.917.

Chosen by ``choose``: the best intent accuracy with at least 90 % rejection (the issue's target).
With a -60 dBFS floor the same sweep gave 0.856 / 0.911 at -0.0038 (0.912 intent without threshold).
The same sweep (-60 dBFS floor) on two voices only (``--quick``: en-us@150, en-gb@165) gave 0.911 / 0.892
at -0.0038 and 0.871 / 0.942 at -0.0036; on en-us@185 and en-gb-x-rp@200 0.817 / 0.958 at -0.0038 and 0.862 / 0.933 at
-0.0042: the voices' scores differ, so the threshold is taken over all six.

Measured and left out: a free phone loop decoded alongside (score minus the loop's) gave the same
intent / rejection as the plain score (0.866 / 0.908 at its best, en-us@185 and en-gb-x-rp@200) at four times
the decoding time; a phone-loop garbage model inside the grammar (``PocketSphinxConfig.garbage_weight``)
rejected more but cost more intent accuracy (1e-20: 0.808 / 0.925 at best) or changed nothing (1e-45);
``-fsgusefiller no`` broke recognition (0.30 intent); a duration-per-phone test did not separate the two.
On the four bench voices (688 clips, offline over the same recognitions): the lowest per-word score as a third
threshold added nothing beyond the pair (0.884 / 0.900 either way); ``Decoder.get_prob()`` is 1.0 for every FSG
hypothesis (no lattice posterior); extra pronunciations "first" F ER S and "pour" P OW R (t-dropping as in the
dictionary's "next(2)", "last(2)"), added before the grammars were loaded, changed no recognition ("first
subtask" is still heard as "third/fourth/fifth subtask", "pour" as "pull", on every voice but en-us@185); whether
the FSG search used the variants was not checked.
"""

THRESHOLDS = tuple(round(-0.0015 - 0.0001 * k, 4) for k in range(0, 46))  # -0.0015 … -0.0060
CONTESTED = tuple(round(-0.0020 - 0.0002 * k, 4) for k in range(14))  # -0.0020 … -0.0046
"""Thresholds for a contested hypothesis (another word sequence in the N-best list), swept against each of
``THRESHOLDS``; the higher of the pair applies to a contested hypothesis."""


SNR_THRESHOLDS = tuple(round(-0.0010 - 0.0001 * k, 4) for k in range(0, 51))  # -0.0010 … -0.0060
PHONE_LOOP_THRESHOLDS = tuple(round(0.0010 - 0.0001 * k, 4) for k in range(0, 61))  # 0.0010 … -0.0050
"""Thresholds on the score against the phone loop (the grammar path's ln score per frame minus the loop's)."""

MIN_REJECTION = 0.90
"""Out-of-grammar rejection the threshold must reach (issue 6's target)."""


def choose(rows: list[dict[str, float]], min_rejection: float = MIN_REJECTION, *,
           per_voice: bool = True) -> dict[str, float]:
    """The threshold with the best intent accuracy among those rejecting at least ``min_rejection`` with
    every voice of the sweep (``worst_voice_rejection``), else over all voices together.

    A false accept makes the robot act on words nobody said, a false reject only makes it ask again, so the
    rejection target comes first, and for each voice: a teacher has one voice, and the voices' scores differ.
    If no threshold reaches it, the best balanced rate (intent + rejection).
    """
    for good in ([r for r in rows[1:] if r["oog_rejection"] >= min_rejection
                  and (not per_voice or r.get("worst_voice_rejection", 1.0) >= min_rejection)],
                 [r for r in rows[1:] if r["oog_rejection"] >= min_rejection]):
        if good:
            return max(good, key=lambda r: (r["intent_accuracy"], r["oog_rejection"]))
    return max(rows[1:], key=lambda r: (round(r["intent_accuracy"] + r["oog_rejection"], 2), r["intent_accuracy"]))


def by_noise(trials) -> dict[str, list]:
    """The trials of each noise condition (``Condition.label`` after the "/")."""
    out: dict[str, list] = {}
    for t in trials:
        out.setdefault(t.condition.split("/")[1], []).append(t)
    return out


SNR_MIN_REJECTION = 0.95
"""Out-of-grammar rejection each noise condition's threshold must reach over the calibration voices together
(issue 15's target; asking it of every voice, with 30 sentences each, left 0.63 intent accuracy)."""


def choose_by_snr(trials, intent_of, thresholds=SNR_THRESHOLDS,
                  min_rejection: float = SNR_MIN_REJECTION) -> tuple[tuple[float, float], ...]:
    """(SNR dB, threshold) anchors for ``PocketSphinxConfig.min_score_by_snr``: for each noise condition of the
    sweep, the threshold ``choose`` picks on that condition's clips alone (rejecting ``min_rejection`` of the
    out-of-grammar clips of all voices together), at the median SNR the recognizer
    measured on them (``Recognition.snr_db``). Conditions whose SNRs overlap are not told apart by the
    recognizer either, so their anchors are merged (the stricter threshold)."""
    import statistics

    anchors: list[tuple[float, float]] = []
    for noise, group in sorted(by_noise(trials).items()):
        snrs = [t.recognition.snr_db for t in group if t.recognition.snr_db is not None]
        if not snrs:
            continue
        best = choose(sweep(group, intent_of, thresholds), min_rejection, per_voice=False)
        anchors.append((round(statistics.median(snrs), 1), best["threshold"]))
    anchors.sort()
    merged: list[tuple[float, float]] = []
    for snr, thr in anchors:
        if merged and snr - merged[-1][0] < 3.0:
            merged[-1] = (merged[-1][0], max(merged[-1][1], thr))
        else:
            merged.append((snr, thr))
    return tuple(merged)


def confirmation_margins(trials, intent_of, threshold_at) -> dict[str, list[float]]:
    """Score minus the threshold that applies (``threshold_at(snr_db)``) for every hypothesis heard as "yes" or
    "no": ``true`` where a yes or no was said, ``false`` where something else was (another sentence or
    out-of-grammar speech)."""
    out: dict[str, list[float]] = {"true": [], "false": []}
    for t in trials:
        text = t.recognition.hypothesis if t.recognition.rejected in (None, "low_score") else None
        if text is None:
            continue
        family = intent_of(text).split()[0]
        if family not in ("yes", "no"):
            continue
        said = intent_of(t.sentence).split()[0] if t.in_grammar else "out_of_grammar"
        margin = t.recognition.score - threshold_at(t.recognition.snr_db)
        out["true" if said == family else "false"].append(round(margin, 5))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two voices (four conditions) instead of six (twelve)")
    parser.add_argument("--noises", default="floor,snr20",
                        help="noise conditions, comma-separated (floor, snrNN); with more than one SNR the "
                             "SNR-dependent thresholds are chosen too (default: floor,snr20)")
    parser.add_argument("--phone-loop", action="store_true",
                        help="score against a free phone loop decoded alongside (PocketSphinxConfig.phone_loop)")
    parser.add_argument("--enrolled", action="store_true",
                        help="each voice enrolled first (teachbot enroll's sentences) and heard by a recognizer of "
                             "its own with its profile: the thresholds for a recognizer that has a voice profile")
    parser.add_argument("--noise-compensation", action="store_true",
                        help="the model compensated for each utterance's noise (PocketSphinxConfig.noise_compensation)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    voices = CALIBRATION_VOICES if args.quick else VOICES
    conditions = [Condition(v, n) for v in voices for n in args.noises.split(",")]
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig
    from teachbot.stages.machine import accepted_families

    config = PocketSphinxConfig(min_score=None, phone_loop=args.phone_loop, noise_compensation=args.noise_compensation)
    if args.enrolled:
        exp, trials = _enrolled_trials(config, voices, conditions)
    else:
        exp = Experiment.build(config=config, stage_families=accepted_families())
        trials = exp.run(conditions, progress=stderr_progress)
    grid, snr_grid = (PHONE_LOOP_THRESHOLDS, PHONE_LOOP_THRESHOLDS) if args.phone_loop else (THRESHOLDS, SNR_THRESHOLDS)
    plain = sweep(trials, exp.intent, grid)
    rows = sweep(trials, exp.intent, grid, CONTESTED)
    best = choose(rows)
    anchors = choose_by_snr(trials, exp.intent, snr_grid)
    if args.json:
        print(json.dumps({"plain": plain, "rows": rows, "chosen": best, "snr_anchors": anchors}))
    else:
        print("one threshold for every hypothesis:")
        _print(plain)
        print("best pairs (threshold, threshold when contested) rejecting at least 90 %:")
        good = sorted((r for r in rows[1:] if r["oog_rejection"] >= MIN_REJECTION),
                      key=lambda r: (r["intent_accuracy"], r["oog_rejection"]), reverse=True)
        _print(good[:12])
        print(f"chosen: {best['threshold']:.4f} / contested {best['contested_threshold']:.4f}")
        print(f"thresholds by SNR (dB, threshold): {anchors}")
    return 0


def _enrolled_trials(config, voices, conditions):
    """Each calibration voice enrolled in each condition's noise (``bench.asr_enroll.enroll_voice``, at the
    voice's own rate) and that condition heard by a recognizer with the profile; the last experiment (for its
    grammar) and all trials."""
    import tempfile
    from dataclasses import replace
    from pathlib import Path

    from teachbot.bench.asr_enroll import enroll_voice
    from teachbot.hardware.audio.tts import EspeakSynthesizer
    from teachbot.stages.machine import accepted_families

    trials, exp = [], None
    with tempfile.TemporaryDirectory(prefix="teachbot-calibration-enroll-") as tmp:
        for i, condition in enumerate(conditions):
            voice = condition.voice
            result = enroll_voice(EspeakSynthesizer(voice), Path(tmp) / f"{i}.mllr", room=condition.noise)
            stderr_progress(f"enrolled {voice.voice}@{voice.rate_wpm} in {condition.noise}: {result.used} "
                            f"recordings, {result.speech_s:.0f} s")
            exp = Experiment.build(config=replace(config, voice_profile=str(result.profile)),
                                   stage_families=accepted_families())
            trials += exp.run([condition], progress=stderr_progress)
    return exp, trials


def _print(rows: list[dict[str, float]]) -> None:
    print(f"{'threshold':>10} {'contested':>10} {'intent':>7} {'sentence':>8} {'oog rej':>7} {'worst voice':>11}")
    for r in rows:
        print(f"{r['threshold']:>10.4f} {r['contested_threshold']:>10.4f} {r['intent_accuracy']:>7.3f} "
              f"{r['sentence_accuracy']:>8.3f} {r['oog_rejection']:>7.3f} {r.get('worst_voice_rejection', 0.0):>11.3f}")




# ------------------------------------------------------------------------------------------------------------
# The second passes on a refused utterance (``speech.understanding.SecondPass``)

SECOND_PASS = """
Run 2026-12-23 (``python -m teachbot.bench.asr_calibration --expected -o rows.json``, load ~6.5 on 2 cores, about
26 minutes): the calibration voices espeak-ng en-us@150 and en-gb@165, the fixed corpus (57 in-grammar sentences)
and its 30 out-of-grammar sentences, floor, 20 and 10 dB SNR, 522 clips through their stage's grammar with the
thresholds of ``DEFAULT_MIN_SCORE_BY_SNR``; each refused clip decoded again through the stage grammar (batch
cepstral mean) and through the narrow grammar of every expectation of its stage. ``choose_second_pass``:

With the engine's word-share check applied to the second passes (as the engine applies it):

                       in-grammar intent (114 per condition)     out-of-grammar rejected (60)
                       first pass   + again                       first pass   + again
  floor (33.3 dB)        98           98   (-0.0034 takes 4 more, rejection 57 -> 55)        57   57
  20 dB (23.8 dB)        98           98   (-0.0034 takes no more right, 3 wrong)            58   58
  10 dB (13.4 dB)        63           63   (-0.0019 takes 4 more and 3 wrong, 56; -0.0022 77, 5 wrong, 51)

  no threshold for ``again``. ``expected`` (answers to a question, 28 per condition; each clip under every
  expectation of its stage): floor -0.0025 (23 right, one wrong act where something else was said, out-of-grammar
  pairs rejected 65 of 68 as before), 20 dB none, 10 dB -0.0016 (15 right; 66 of 68 rejected as before).
  (A first choice had counted one-word hypotheses that the engine refuses for their share of the utterance:
  again -0.0013 at 10 dB, "taking" 5 of them; ``teachbot bench asr`` then took none.)

The same utterance decoded again with the whole utterance's cepstral mean scores 0.0002 to 0.0009 per frame
better (the live mean lags), out-of-grammar speech as much, so the thresholds of the second passes are their own.
The narrow grammars fit out-of-grammar speech about as well as the stage grammar (the per-frame score is mostly
the silence and filler models'): at the floor the best-scoring out-of-grammar narrow hypothesis scored -0.00243,
the right answers -0.00236 to -0.00351.
"""

NARROW_THRESHOLDS = tuple(round(-0.0008 - 0.0001 * k, 4) for k in range(0, 43))  # -0.0008 … -0.0050
NO_THRESHOLD = ((0.0, -1e9),)
"""Anchors that accept every hypothesis (the raw narrow score is recorded)."""


def stage_expectations() -> dict[str, tuple[frozenset[str], ...]]:
    """The families of every ``Expecting`` each stage can give (``Stage.expectations``)."""
    from teachbot.stages.machine import build_stages

    return {name: tuple(e.families for e in stage.expectations) for name, stage in build_stages().items()}


def run_expected(exp, conditions, progress=None) -> list[dict]:
    """Every clip of ``exp`` under ``conditions`` through its stage's grammar with the production thresholds,
    then again through the narrow grammar of each expectation of its stage that could apply: for an in-grammar
    sentence the one it answers (``"answer"``) and one it does not (``"other"``), for an out-of-grammar one
    every expectation of the stage (``"oog"``). The narrow passes are recorded without threshold."""
    from teachbot.hardware.audio.microphone import Listener, WavFileSource
    from teachbot.speech.evaluation import make_clip

    expectations = stage_expectations()
    stage_of_grammar = {exp.speech.grammar_name(s): s for s in expectations}
    rows: list[dict] = []
    total = len(conditions) * len(exp.sentences)
    done = 0
    for ci, cond in enumerate(conditions):
        for si, (text, in_grammar) in enumerate(exp.sentences):
            gname = exp.stage_of[(text, in_grammar)]
            stage = stage_of_grammar[gname]
            done += 1
            clip, _end = make_clip(text, cond.voice, cond.noise, seed=1000 * ci + si)
            exp.speech.set_stage(stage)
            exp.speech.expect(None)
            heard = Listener(exp.recognizer, main_grammar=gname).listen_once(WavFileSource(clip))
            if heard is None:
                continue
            full = heard.recognition
            family = exp.intent(text).split()[0] if in_grammar else None
            passes = []
            if full.text is None:  # the stage grammar again, with the whole utterance's cepstral mean
                again = exp.recognizer.redecode(gname, min_score_by_snr=NO_THRESHOLD)
                if again is not None:
                    passes.append({"role": "again", "expected": None, "hypothesis": again.hypothesis,
                                   "rejected": again.rejected, "score": again.score,
                                   "word_share": again.word_share, "seconds": again.timings.finalize_s})
            for families in expectations.get(stage, ()):
                if in_grammar:
                    role = "answer" if family in families else "other"
                    if role == "other" and any(p["role"] == "other" for p in passes):
                        continue
                else:
                    role = "oog"
                name = exp.speech.expect(families)
                # the narrow pass runs only where the stage grammar refused
                second = exp.recognizer.redecode(name, min_score_by_snr=NO_THRESHOLD) \
                    if name and full.text is None else None
                passes.append({"role": role, "expected": sorted(families),
                               "hypothesis": second.hypothesis if second else None,
                               "rejected": second.rejected if second else "not_run",
                               "score": second.score if second else None,
                               "word_share": second.word_share if second else None,
                               "seconds": second.timings.finalize_s if second else 0.0})
            exp.speech.expect(None)
            rows.append({"sentence": text, "in_grammar": in_grammar, "stage": stage, "condition": cond.label,
                         "noise": cond.noise, "full": {"text": full.text, "hypothesis": full.hypothesis,
                                                       "rejected": full.rejected, "score": full.score,
                                                       "threshold": full.threshold, "snr_db": full.snr_db},
                         "passes": passes})
            if progress and (len(rows) % 25 == 0 or done == total):
                progress(f"asr expected: {done}/{total} clips ({len(rows)} measured)")
    return rows


def narrow_outcomes(rows: list[dict], intent_of, threshold: float, *, agree: float | None = None) -> dict:
    """What the full pass and then the narrow pass at ``threshold`` decide (``agree``: a more lenient threshold
    for a narrow hypothesis whose intent is the full pass's refused hypothesis'), per role: ``answer`` (intent
    right), ``other`` (in-grammar sentence under an expectation it does not answer: intent right), ``oog``
    (rejected)."""
    out = {"answer": [0, 0], "other": [0, 0], "oog": [0, 0], "answer_full_only": [0, 0]}
    for r in rows:
        full = r["full"]
        want = intent_of(r["sentence"]) if r["in_grammar"] else None
        for p in r["passes"]:
            text = full["text"]
            if text is None and p["hypothesis"] is not None and p["rejected"] in (None, "low_score"):
                limit = threshold
                if agree is not None and full["hypothesis"] is not None and \
                        intent_of(full["hypothesis"]) == intent_of(p["hypothesis"]):
                    limit = min(threshold, agree)
                if p["score"] >= limit:
                    text = p["hypothesis"]
            good = (text is None) if p["role"] == "oog" else (text is not None and intent_of(text) == want)
            out[p["role"]][0] += good
            out[p["role"]][1] += 1
            if p["role"] == "answer":
                ok = full["text"] is not None and intent_of(full["text"]) == want
                out["answer_full_only"][0] += ok
                out["answer_full_only"][1] += 1
    return {k: (v[0] / v[1] if v[1] else None, v[1]) for k, v in out.items()}


def expected_main(argv: list[str] | None = None) -> int:
    """``python -m teachbot.bench.asr_calibration --expected -o rows.json``: the narrow pass's calibration
    rows on the calibration voices (floor, 20 and 10 dB SNR)."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--expected", action="store_true")
    parser.add_argument("-o", "--output", required=True)
    parser.add_argument("--noises", default="floor,snr20,snr10")
    args = parser.parse_args(argv)
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE
    from teachbot.stages.machine import accepted_families

    exp = Experiment.build(min_score=DEFAULT_MIN_SCORE, stage_families=accepted_families())
    conditions = [Condition(v, n) for v in CALIBRATION_VOICES for n in args.noises.split(",")]
    rows = run_expected(exp, conditions, progress=stderr_progress)
    with open(args.output, "w", encoding="utf-8") as handle:
        json.dump(rows, handle)
    from teachbot.speech.understanding import DEFAULT_CONFIRMATION

    chosen = choose_second_pass(rows, exp.intent, margin=DEFAULT_CONFIRMATION.min_margin or 0.0)
    print(json.dumps({"again": chosen["again"], "expected": chosen["expected"],
                      "table": {k: {n: v for n, v in t.items() if "sweep" not in n} for k, t in chosen["table"].items()}}))
    return 0


def _taken(p: dict | None, threshold: float, margin: float, intent_of) -> str | None:
    """A recorded second pass's words if they pass ``threshold`` (a "yes" or "no" by ``margin`` more) and take
    the share of the utterance the engine asks (``pocketsphinx_engine.DEFAULT_MIN_WORD_SHARE``)."""
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_WORD_SHARE

    if p is None or p["hypothesis"] is None or p["rejected"] not in (None, "low_score") or p["score"] < threshold:
        return None
    share = p.get("word_share")
    if share is not None and share < DEFAULT_MIN_WORD_SHARE:  # the engine refuses these whatever the score
        return None
    if intent_of(p["hypothesis"]).split()[0] in ("yes", "no") and p["score"] - threshold < margin:
        return None
    return p["hypothesis"]


def choose_second_pass(rows: list[dict], intent_of, *, margin: float,
                       thresholds=SNR_THRESHOLDS, min_rejection: float = SNR_MIN_REJECTION) -> dict:
    """(SNR dB, threshold) anchors for ``SecondPass.again`` and ``SecondPass.expected`` from ``run_expected``'s
    rows, per noise condition at the median SNR of its clips. For each pass, the threshold with the best intent
    accuracy (``again``: every in-grammar clip; ``expected``: the answers to a question) such that out-of-grammar
    rejection after the pass (every expectation of the stage, for ``expected``) stays at ``min_rejection`` (or,
    where the first pass alone is under it, does not fall), and the pass acts on at most one wrong intent for
    every two right ones (a wrong act costs more than asking again). A condition where no threshold adds a right
    intent gets 0.0: the pass takes nothing there. ``margin``: the confirmation margin "yes" and "no" need."""
    out: dict = {"again": [], "expected": [], "table": {}}
    for noise in sorted({r["noise"] for r in rows}):
        group = [r for r in rows if r["noise"] == noise]
        snr = round(statistics.median(r["full"]["snr_db"] for r in group if r["full"]["snr_db"] is not None), 1)

        def first(r):
            return r["full"]["text"]

        def after_again(r, t):
            if first(r) is not None or t is None:
                return first(r)
            return _taken(next((p for p in r["passes"] if p["role"] == "again"), None), t, margin, intent_of)

        def score(decide, items):
            """(right, wrong among the pass's own, in-grammar n, out-of-grammar rejected, n)"""
            right = wrong = n = rej = m = 0
            for r, want, base in items:
                text = decide(r)
                if want is None:
                    m += 1
                    rej += text is None
                else:
                    n += 1
                    ok = text is not None and intent_of(text) == want
                    right += ok
                    wrong += text is not None and not ok and base is None
            return right, wrong, n, rej, m

        def pick(items, make, baseline):
            base = score(lambda r: baseline(r), items)
            floor_rej = min(min_rejection, base[3] / base[4]) if base[4] else 0.0
            best, table = (0.0, base), []
            for t in thresholds:
                got = score(make(t), items)
                table.append((t, got))
                added_right = got[0] - base[0]
                if got[4] and got[3] / got[4] < floor_rej - 1e-9:
                    continue
                if added_right <= 0 or got[1] - base[1] > added_right / 2:
                    continue
                if got[0] > best[1][0]:
                    best = (t, got)
            return best[0], table

        ins = [(r, intent_of(r["sentence"]) if r["in_grammar"] else None, first(r)) for r in group]
        t_again, table_a = pick(ins, lambda t: (lambda r: after_again(r, t)), first)
        t_a = t_again if t_again != 0.0 else None
        # one item per narrow pass: its row with that pass first and the stage grammar's again pass after it
        pairs = [(dict(r, passes=[p, *(q for q in r["passes"] if q["role"] == "again")]),
                  intent_of(r["sentence"]) if p["role"] != "oog" else None, after_again(r, t_a))
                 for r in group for p in r["passes"] if p["role"] in ("answer", "oog", "other")]

        def after_expected(t):
            def decide(r):
                text = after_again(r, t_a)
                return text if text is not None else _taken(r["passes"][0], t, margin, intent_of)
            return decide

        answers = [x for x in pairs if x[0]["passes"][0]["role"] in ("answer", "oog")]
        # the wrong intents it acts on count where something else than asked was said too
        t_expected, table_e = pick(pairs, after_expected, lambda r: after_again(r, t_a))
        others = score(after_expected(t_expected), [x for x in pairs if x[0]["passes"][0]["role"] == "other"])
        out["again"].append((snr, t_again))
        out["expected"].append((snr, t_expected))
        out["table"][noise] = {"snr_db": snr, "again": t_again, "expected": t_expected,
                               "first_pass": score(first, ins), "after_again": score(lambda r: after_again(r, t_a), ins),
                               "answers_after_both": score(after_expected(t_expected), answers),
                               "others_after_both": others,
                               "again_sweep": table_a, "expected_sweep": table_e}
    out["again"] = tuple(sorted(out["again"]))
    out["expected"] = tuple(sorted(out["expected"]))
    return out


if __name__ == "__main__":  # pragma: no cover
    sys.exit(expected_main() if "--expected" in sys.argv else main())
