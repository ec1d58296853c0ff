"""`teachbot bench asr`: speech recognition on synthesized teacher utterances.

In-grammar sentences of every stage (``teachbot.hardware.audio.evaluation.CORPUS``)
and out-of-grammar sentences are spoken by espeak-ng voices at several rates,
given a microphone-like noise floor or 20 dB SNR noise, and recognized through
the same listener path as the microphone (endpointing with its pre-roll, the
stage's strict grammar from ``phrases.py``, the calibrated rejection thresholds).
The threshold's sweep (``calibrate.py``) covers these four voices and two more, so
the figures here are not on unseen voices; the held-out voices (``evaluation.HELD_OUT_VOICES``, reported apart
under ``held_out``) are. Intent accuracy compares the intent parsed from the
recognized words with the intent of the sentence that was spoken (the same
``teachbot.grammar`` parse as typed input).
"""

from __future__ import annotations

import os
import statistics
import time

REFERENCE = {"intent_accuracy": 0.95, "oog_rejection": 0.90, "rtf": 0.3, "latency_last_sample_ms": 50.0,
             "latency_end_of_speech_ms": 500.0}


def _voices():
    from teachbot.hardware.audio.evaluation import BENCH_VOICES

    quick = os.environ.get("TEACHBOT_BENCH_QUICK")
    return BENCH_VOICES[:1] if quick else BENCH_VOICES


def _held_out_voices():
    from teachbot.hardware.audio.evaluation import HELD_OUT_VOICES

    return () if os.environ.get("TEACHBOT_BENCH_QUICK") else HELD_OUT_VOICES


def measure(args) -> dict:
    from teachbot.hardware.audio.evaluation import Condition, Experiment, stderr_progress
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE, DEFAULT_MIN_SCORE_CONTESTED

    t0 = time.perf_counter()
    exp = Experiment.build(min_score=DEFAULT_MIN_SCORE)
    conditions = [Condition(v, n) for v in _voices() for n in ("floor", "snr20")]
    stderr_progress(f"asr: {len(exp.sentences)} sentences x {len(conditions)} conditions")
    trials = exp.run(conditions, progress=stderr_progress)
    ins = [t for t in trials if t.in_grammar]
    oogs = [t for t in trials if not t.in_grammar]
    expected = {t.sentence: exp.intent(t.sentence) for t in ins}
    cache: dict[str | None, str] = {}

    def intent(text):
        if text not in cache:
            cache[text] = exp.intent(text)
        return cache[text]

    def intent_right(t) -> bool:
        return t.recognition.text is not None and intent(t.recognition.text) == expected[t.sentence]

    held_out = None
    held = [Condition(v, n) for v in _held_out_voices() for n in ("floor", "snr20")]
    if held:
        stderr_progress(f"asr: held-out voices, {len(exp.sentences)} sentences x {len(held)} conditions")
        # a fresh recognizer, so nothing of the bench clips (cepstral mean) carries over
        h_exp = Experiment.build(min_score=DEFAULT_MIN_SCORE)
        h_trials = h_exp.run(held, progress=stderr_progress)
        h_ins = [t for t in h_trials if t.in_grammar]
        h_oogs = [t for t in h_trials if not t.in_grammar]
        rows: dict[str, dict[str, float]] = {}
        for t in h_ins:
            row = rows.setdefault(t.condition, {"n": 0, "intent": 0, "sentence": 0})
            row["n"] += 1
            row["intent"] += intent_right(t)
            row["sentence"] += t.correct
        for row in rows.values():
            row["intent_accuracy"] = row.pop("intent") / row["n"]
            row["sentence_accuracy"] = row.pop("sentence") / row["n"]
        held_out = {
            "voices": [f"{v.voice}@{v.rate_wpm}" for v in _held_out_voices()],
            "intent_accuracy": sum(map(intent_right, h_ins)) / len(h_ins),
            "sentence_accuracy": sum(t.correct for t in h_ins) / len(h_ins),
            "oog_rejection": sum(t.recognition.text is None for t in h_oogs) / len(h_oogs),
            "clips": len(h_trials),
            "per_condition": rows,
            "errors": [{"said": t.sentence, "heard": t.recognition.hypothesis, "rejected": t.recognition.rejected,
                        "condition": t.condition} for t in h_ins if not intent_right(t)][:40],
        }

    intent_ok = [intent_right(t) for t in ins]
    sentence_ok = [t.correct for t in ins]
    per_condition: dict[str, dict[str, float]] = {}
    for t, ok_i, ok_s in zip(ins, intent_ok, sentence_ok):
        row = per_condition.setdefault(t.condition, {"n": 0, "intent": 0, "sentence": 0})
        row["n"] += 1
        row["intent"] += ok_i
        row["sentence"] += ok_s
    for row in per_condition.values():
        row["intent_accuracy"] = row.pop("intent") / row["n"]
        row["sentence_accuracy"] = row.pop("sentence") / row["n"]
    audio = sum(t.recognition.timings.audio_s for t in trials)
    work = sum(t.recognition.timings.decode_s + t.recognition.timings.finalize_s for t in trials)
    finals = [t.recognition.timings.finalize_s * 1000 for t in trials if t.detected_s is not None]
    eos = [t.latency_eos_s * 1000 for t in trials if t.latency_eos_s is not None]
    errors = [{"said": t.sentence, "heard": t.recognition.hypothesis, "rejected": t.recognition.rejected,
               "condition": t.condition} for t, ok in zip(ins, intent_ok) if not ok]
    false_accepts = [{"said": t.sentence, "heard": t.recognition.text, "condition": t.condition}
                     for t in oogs if t.recognition.text is not None]
    return {
        "intent_accuracy": sum(intent_ok) / len(ins),
        "sentence_accuracy": sum(sentence_ok) / len(ins),
        "oog_rejection": sum(t.recognition.text is None for t in oogs) / len(oogs),
        "rtf": work / audio if audio else 0.0,
        "latency_last_sample_ms": statistics.median(finals) if finals else None,
        "latency_last_sample_p90_ms": _p90(finals),
        "latency_end_of_speech_ms": statistics.median(eos) if eos else None,
        "latency_end_of_speech_p90_ms": _p90(eos),
        "min_score": DEFAULT_MIN_SCORE,
        "min_score_contested": DEFAULT_MIN_SCORE_CONTESTED,
        "load_average": _load(),
        "clips": len(trials),
        "in_grammar_clips": len(ins),
        "oog_clips": len(oogs),
        "per_condition": per_condition,
        "errors": errors[:40],
        "false_accepts": false_accepts[:40],
        "held_out": held_out,
        "seconds": time.perf_counter() - t0,
    }


def _load():
    """The 1-minute load average while measuring (2 shared cores here): speed figures depend on it."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def _p90(values):
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(0.9 * (len(ordered) - 1))))]


def report(result: dict) -> str:
    def pct(x):
        return f"{100 * x:.1f} %"

    lines = [
        "ASR benchmark (PocketSphinx, strict stage grammars of phrases.py, espeak-ng voices)",
        f"  clips: {result['in_grammar_clips']} in-grammar, {result['oog_clips']} out-of-grammar",
        f"  intent accuracy      {pct(result['intent_accuracy']):>8}   target >= 95 %",
        f"  sentence accuracy    {pct(result['sentence_accuracy']):>8}",
        f"  out-of-grammar rej.  {pct(result['oog_rejection']):>8}   target >= 90 %",
        f"  real-time factor     {result['rtf']:>8.3f}   target <= 0.3 (load average {result.get('load_average')})",
        f"  last sample -> text  {result['latency_last_sample_ms']:>6.1f} ms   target <= 50 ms "
        f"(p90 {result['latency_last_sample_p90_ms']:.1f} ms)",
        f"  end of speech -> text{result['latency_end_of_speech_ms']:>6.0f} ms   target <= 500 ms "
        f"(p90 {result['latency_end_of_speech_p90_ms']:.0f} ms; endpointing included)",
        "  reference: users rated the response 'without delay' 3.8/5 (thesis user study)",
        "  per condition (intent / sentence):",
    ]
    for name, row in sorted(result["per_condition"].items()):
        lines.append(f"    {name:<28} {pct(row['intent_accuracy']):>8} {pct(row['sentence_accuracy']):>8}")
    held = result.get("held_out")
    if held:
        lines += [
            f"  held-out voices ({', '.join(held['voices'])}; not used by the sweep or any tuning, {held['clips']} clips):",
            f"    intent {pct(held['intent_accuracy'])}, sentence {pct(held['sentence_accuracy'])}, "
            f"out-of-grammar rejection {pct(held['oog_rejection'])}",
        ]
        for name, row in sorted(held["per_condition"].items()):
            lines.append(f"    {name:<28} {pct(row['intent_accuracy']):>8} {pct(row['sentence_accuracy']):>8}")
    return "\n".join(lines)
