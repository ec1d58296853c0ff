"""A quick look at frequency warping (vocal tract length normalization) for PocketSphinx, on calibration voices.

Run ``python -m teachbot.bench.asr_warp [--noises floor,snr20,snr10] [--warps 0.88,...,1.12]``: the first
``--in-grammar`` sentences of ``speech.evaluation.CORPUS`` (three a stage) and the first ``--oog`` of
``OUT_OF_GRAMMAR``, spoken by ``evaluation.CALIBRATION_VOICES`` (``--voices`` picks others of
``evaluation.VOICES`` by index, never a held-out voice of ``bench.asr``), are decoded through their stage grammar
by a fresh recognizer for every warp factor (PocketSphinx's ``warp_type`` ``inverse_linear``: the filterbank sees
frequency f as f / factor), voice and noise, primed with three of the voice's clips. It prints, per voice, noise
and warp, the mean ln score per frame of the in-grammar clips and how many were heard with the right intent, and
per noise the separation of in-grammar from out-of-grammar clips: the share of in-grammar clips with the right
intent above the score that rejects 95 % of the out-of-grammar ones, and the chance that an in-grammar clip scores
over an out-of-grammar one (AUC), for every fixed warp and for the best-scoring of several warps per utterance.
The result is in ``bench.asr.MEASURED``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from typing import Iterable, Sequence

WARPS = (0.88, 0.92, 0.96, 1.0, 1.04, 1.08, 1.12)

REJECTED = -1.0
"""The score an utterance counts with when it gave no hypothesis or one its grammar refuses."""


def look(voices, noises: Sequence[str], warps: Sequence[float], *, n_in: int = 20, n_oog: int = 20,
         progress=None) -> list[dict]:
    """One row per (warp, voice, noise, sentence): ``score``, ``hypothesis``, ``intent_ok`` (the hypothesis has
    the sentence's intent), ``accepted`` (the recognizer's own thresholds passed it), ``in_grammar``."""
    from teachbot.hardware.audio.microphone import Listener, WavFileSource
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig
    from teachbot.speech.evaluation import Experiment, make_clip
    from teachbot.stages.machine import accepted_families

    families = accepted_families()
    clips: dict = {}
    rows: list[dict] = []
    for warp in warps:
        config = PocketSphinxConfig(decoder_options={"warp_type": "inverse_linear", "warp_params": f"{warp:g}"})
        for vi, voice in enumerate(voices):
            for noise in noises:
                exp = Experiment.build(config=config, stage_families=families, per_stage=3, oog=n_oog)
                ins = [s for s, ig in exp.sentences if ig][:n_in]
                oogs = [s for s, ig in exp.sentences if not ig][:n_oog]
                said = [(s, True) for s in ins] + [(s, False) for s in oogs]
                for si, (s, ig) in enumerate(said):
                    key = (voice, noise, s)
                    if key not in clips:
                        clips[key] = make_clip(s, voice, noise, seed=1000 * vi + si)[0]
                exp.recognizer.prime(b"".join(clips[(voice, noise, s)].to_bytes() for s in ins[-3:]))
                for s, ig in said:
                    listener = Listener(exp.recognizer, main_grammar=exp.stage_of[(s, ig)])
                    heard = listener.listen_once(WavFileSource(clips[(voice, noise, s)]))
                    r = heard.recognition if heard is not None else None
                    refused = r is None or r.hypothesis is None or r.rejected in ("grammar", "no_hypothesis")
                    rows.append({
                        "warp": warp, "voice": f"{voice.voice}@{voice.rate_wpm}", "noise": noise, "sentence": s,
                        "in_grammar": ig, "hypothesis": None if r is None else r.hypothesis,
                        "score": REJECTED if refused or r.score is None or not math.isfinite(r.score) else r.score,
                        "intent_ok": bool(ig and r is not None and r.hypothesis
                                          and exp.intent(r.hypothesis) == exp.intent(s)),
                        "accepted": bool(r is not None and r.text is not None),
                    })
                if progress:
                    progress(f"warp {warp:g} {voice.voice}@{voice.rate_wpm} {noise}: done")
    return rows


def separation(rows: Iterable[dict], rejection: float = 0.95) -> dict:
    """``intent_at_rejection``: the share of in-grammar rows with the right intent whose score is over the
    lowest threshold rejecting ``rejection`` of the out-of-grammar rows; ``auc``: the chance that an in-grammar
    row scores over an out-of-grammar one (ties count half)."""
    rows = list(rows)
    ins = [r for r in rows if r["in_grammar"]]
    oogs = sorted(r["score"] for r in rows if not r["in_grammar"])
    if not ins or not oogs:
        return {"intent_at_rejection": None, "threshold": None, "auc": None, "n_in": len(ins), "n_oog": len(oogs)}
    k = math.ceil(rejection * len(oogs))
    threshold = oogs[k - 1]
    ok = sum(1 for r in ins if r["intent_ok"] and r["score"] > threshold)
    pairs = sum((a["score"] > b) + 0.5 * (a["score"] == b) for a in ins for b in oogs)
    return {"intent_at_rejection": ok / len(ins), "threshold": threshold, "auc": pairs / (len(ins) * len(oogs)),
            "n_in": len(ins), "n_oog": len(oogs)}


def best_of(rows: Iterable[dict], warps: Sequence[float]) -> list[dict]:
    """Per utterance (voice, noise, sentence), the row of the best-scoring warp among ``warps``: what several
    decoders fed the same stream, the best hypothesis taken, would hear."""
    chosen: dict = {}
    for r in rows:
        if r["warp"] not in warps:
            continue
        key = (r["voice"], r["noise"], r["sentence"], r["in_grammar"])
        if key not in chosen or r["score"] > chosen[key]["score"]:
            chosen[key] = r
    return list(chosen.values())


def report(rows: Sequence[dict], warps: Sequence[float]) -> str:
    lines = []
    for noise in dict.fromkeys(r["noise"] for r in rows):
        lines.append(f"{noise}:")
        for voice in dict.fromkeys(r["voice"] for r in rows):
            for w in warps:
                sel = [r for r in rows if r["noise"] == noise and r["voice"] == voice and r["warp"] == w
                       and r["in_grammar"]]
                scores = [r["score"] for r in sel if r["score"] > REJECTED]
                lines.append(f"  {voice:<16} warp {w:5.2f}  mean score "
                             f"{statistics.fmean(scores) if scores else float('nan'):.5f}  intent heard "
                             f"{sum(r['intent_ok'] for r in sel)}/{len(sel)}  and accepted "
                             f"{sum(r['intent_ok'] and r['accepted'] for r in sel)}")
        here = [r for r in rows if r["noise"] == noise]
        variants = [(f"fixed {w:g}", [r for r in here if r["warp"] == w]) for w in warps]
        if len(warps) > 1:
            variants.append((f"best of {len(warps)} per utterance", best_of(here, warps)))
        if 1.0 in warps and len(warps) > 3:
            i = list(warps).index(1.0)
            trio = tuple(warps[max(0, i - 1):i + 2])
            variants.append((f"best of {'/'.join(f'{w:g}' for w in trio)}", best_of(here, trio)))
        for name, sel in variants:
            s = separation(sel)
            if s["auc"] is None:
                continue
            lines.append(f"    {name:<24} intent at 95 % rejection {s['intent_at_rejection']:.3f} "
                         f"(threshold {s['threshold']:.5f}), AUC {s['auc']:.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from teachbot.speech.evaluation import CALIBRATION_VOICES, VOICES, stderr_progress

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noises", default="floor,snr20,snr10")
    parser.add_argument("--warps", default=",".join(f"{w:g}" for w in WARPS))
    parser.add_argument("--voices", default="", help="indices into evaluation.VOICES (default: the calibration's)")
    parser.add_argument("--in-grammar", type=int, default=20)
    parser.add_argument("--oog", type=int, default=20)
    parser.add_argument("--json", metavar="FILE", help="write the rows there")
    args = parser.parse_args(argv)
    voices = tuple(VOICES[int(i)] for i in args.voices.split(",")) if args.voices else CALIBRATION_VOICES
    warps = tuple(float(w) for w in args.warps.split(","))
    rows = look(voices, args.noises.split(","), warps, n_in=args.in_grammar, n_oog=args.oog, progress=stderr_progress)
    if args.json:
        import json

        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(rows, handle, indent=0)
    print(report(rows, warps))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
