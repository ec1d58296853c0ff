"""The recognizer's confusions on the dialogue bench's teacher answers, measured once and stored with provenance.

``python -m teachbot.bench.confusions [--quick] [-o PATH]`` synthesizes every answer the scripted teacher of
``teachbot bench dialogue`` gives for Lay out Table and Pour Liquid (names, step counts, hand actions, "yes",
"no, that is wrong"; ``teacher_sentences``), and recognizes each clip through the introduction stage's speech
grammar with the stage's recognizer (PocketSphinx), through the same listener and WAV file path as
``teachbot listen``. Two blocks, kept apart:

``held_out``: the held-out voices of ``teachbot bench asr`` (``asr.HELD_OUT_VOICES``: flite awb, rms, slt, kal16;
espeak-ng en-gb-scotland, en-029, en-gb-x-gbclan, en-us+f4), each sentence once by every voice, the other factors drawn in turn
from the speech bench's rates (130-200 wpm), noises (floor, 20 dB, 10 dB SNR), file rates and channels. This is
the confusion channel's material (``teachbot bench dialogue``'s ``misheard`` block samples from it) and nothing
is chosen on it.

``calibration``: the speech bench's calibration voices (espeak-ng en-us@150 and en-gb@165, floor and 20 dB SNR):
the material the confidence threshold of the dialogue's confirmation policy (``dialogue.confirmation``) is read
from. It never enters the channel.

The file is ``teachbot/data/speech_confusions.json`` (``teachbot-speech-confusions/1``): one row per clip (what
was said, what was accepted or ``null``, the hypothesis, why it was rejected, the engine's score, the condition)
and the provenance (voices, commit, date, command).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

FORMAT = "teachbot-speech-confusions/1"
DATA_FILE = Path(__file__).resolve().parents[1] / "data" / "speech_confusions.json"
TASK_FILES = ("lay_out_table", "pour_liquid")
TASKS_DIR = Path(__file__).resolve().parents[1] / "data" / "tasks"  # the dialogue bench's task files
NUMBER_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven",
                "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen", "twenty")
STAGE = "introduction"
CONDITIONS_PER_SENTENCE = 8  # held out: each sentence by every held-out voice once, the other factors in turn


def steps_words(count: int) -> str:
    return NUMBER_WORDS[count] if 0 <= count < len(NUMBER_WORDS) else str(count)


def hand_words(actions) -> str:
    return " and ".join(f"{a} gripper" for a in actions)


def hand_answer(actions) -> str:
    return f"the hand action is {hand_words(actions)}" if actions else "there is no hand action"


def steps_answer(node: dict) -> str:
    if "children" in node:
        return f"it has {steps_words(len(node['children']))} steps"
    return f"it is a primitive subtask and {hand_answer(node.get('hand_actions', []))}"


def name_answer(node: dict, is_root: bool) -> str:
    return f"the {'task' if is_root else 'subtask'} name is {node['name']}"


CONFIRMATIONS = ("yes", "yes it is")
CORRECTION = "no that is wrong"


def teacher_sentences(structure: dict) -> list[str]:
    """Every sentence the scripted teacher can say about this tree (answers, confirmations, the correction)."""
    out: list[str] = []

    def walk(node, is_root):
        out.append(name_answer(node, is_root))
        out.append(steps_answer(node))
        if "children" not in node:
            out.append(hand_answer(node.get("hand_actions", [])))
        for child in node.get("children", []):
            walk(child, False)

    walk(structure, True)
    out.extend(CONFIRMATIONS)
    out.append(CORRECTION)
    return list(dict.fromkeys(out))


def _structures() -> list[dict]:
    return [json.loads((TASKS_DIR / f"{t}.json").read_text(encoding="utf-8")) for t in TASK_FILES]


def all_sentences() -> list[str]:
    return list(dict.fromkeys(s for st in _structures() for s in teacher_sentences(st)))


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _finite(value):
    return value if isinstance(value, float) and math.isfinite(value) else None


def _row(sentence: str, rec, condition: str, speech=None) -> dict:
    """One clip: ``heard`` is what the dialogue receives (the recognizer's accepted words after the speech input's
    check of a "yes" or "no", ``SpeechInput.understand``), ``accepted`` what the recognizer accepted; ``margin``
    is the score over the threshold the recognizer applied to this utterance (its SNR's)."""
    understood = speech.understand(rec).recognition if speech is not None else rec
    score, threshold = _finite(rec.score), _finite(rec.threshold)
    return {"said": sentence, "heard": understood.text, "accepted": rec.text, "hypothesis": rec.hypothesis,
            "rejected": understood.rejected, "score": score, "threshold": threshold,
            "margin": score - threshold if score is not None and threshold is not None else None,
            "snr_db": _finite(rec.snr_db), "word_share": _finite(rec.word_share), "contested": rec.contested,
            "condition": condition}


def measure_held_out(exp, sentences: list[str], conditions_per_sentence: int, progress) -> list[dict]:
    from teachbot.bench.asr import Clip, _conditions, _render
    from teachbot.hardware.audio.base import Recognition
    from teachbot.hardware.audio.microphone import Listener, WavFileSource

    rows = []
    gname = exp.speech.grammar_name(STAGE)
    exp.speech.set_stage(STAGE)
    k = 0
    with tempfile.TemporaryDirectory(prefix="teachbot-confusions-") as tmp:
        path = Path(tmp) / "clip.wav"
        for si, sentence in enumerate(sentences):
            for cond in _conditions(conditions_per_sentence, k):
                _render(Clip(sentence, STAGE, True, cond, "teacher"), path, seed=7907 * k + 3)
                heard = Listener(exp.recognizer, main_grammar=gname).listen_once(WavFileSource(path))
                rec = heard.recognition if heard is not None else Recognition(text=None, rejected="no_speech")
                rows.append(_row(sentence, rec, cond.label, exp.speech))
                k += 1
            progress(f"confusions held-out: {si + 1}/{len(sentences)} sentences")
    return rows


def measure_calibration(exp, sentences: list[str], progress, noises=("floor", "snr20")) -> list[dict]:
    from teachbot.speech.evaluation import CALIBRATION_VOICES, Condition, run_trials

    exp.speech.set_stage(STAGE)
    conditions = [Condition(v, n) for v in CALIBRATION_VOICES for n in noises]
    trials = run_trials(exp.recognizer, exp.speech.grammar_name(STAGE), [(s, True) for s in sentences], conditions,
                        progress=progress)
    return [_row(t.sentence, t.recognition, t.condition, exp.speech) for t in trials]


def measure(quick: bool = False, progress=None) -> dict:
    from teachbot.bench.asr import HELD_OUT_VOICES
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE, DEFAULT_MIN_SCORE_BY_SNR
    from teachbot.speech.evaluation import CALIBRATION_VOICES, Experiment, stderr_progress
    from teachbot.stages.machine import accepted_families

    progress = progress or stderr_progress
    t0 = time.perf_counter()
    sentences = all_sentences()
    if quick:
        sentences = sentences[:2] + [CORRECTION]
    families = accepted_families()
    # a fresh recognizer per block, so nothing of one block (the cepstral mean) carries over to the other
    held = Experiment.build(min_score=DEFAULT_MIN_SCORE, stage_families=families, per_stage=0, oog=0)
    held_rows = measure_held_out(held, sentences, 1 if quick else CONDITIONS_PER_SENTENCE, progress)
    cal = Experiment.build(min_score=DEFAULT_MIN_SCORE, stage_families=families, per_stage=0, oog=0)
    cal_rows = measure_calibration(cal, sentences, progress, noises=("floor",) if quick else ("floor", "snr20"))
    return {
        "format": FORMAT,
        "provenance": {
            "command": "python -m teachbot.bench.confusions" + (" --quick" if quick else ""),
            "commit": _commit(),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "recognizer": "PocketSphinx, the introduction stage's speech grammar, min_score "
                          f"{DEFAULT_MIN_SCORE}, thresholds by SNR {list(DEFAULT_MIN_SCORE_BY_SNR)}, the speech "
                          "input's yes/no evidence (DEFAULT_CONFIRMATION)",
            "stage": STAGE,
            "held_out_voices": [f"{e}:{v}" for e, v in HELD_OUT_VOICES],
            "calibration_voices": [f"espeak-ng:{v.voice}@{v.rate_wpm}" for v in CALIBRATION_VOICES],
            "sentences": sentences,
            "seconds": round(time.perf_counter() - t0, 1),
            "quick": quick,
        },
        "held_out": held_rows,
        "calibration": cal_rows,
    }


def load(path: Path | None = None) -> dict:
    """The stored confusions; a clear error naming the file and the key when it is unusable."""
    from teachbot.errors import TeachbotError

    path = Path(path) if path is not None else DATA_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise TeachbotError(f"the confusion file {path} cannot be read ({exc}).") from None
    if data.get("format") != FORMAT:
        raise TeachbotError(f"the confusion file {path} is not {FORMAT} (key 'format').")
    for key in ("held_out", "calibration", "provenance"):
        if key not in data:
            raise TeachbotError(f"the confusion file {path} has no '{key}'.")
    return data


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m teachbot.bench.confusions", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="three sentences, one condition each (a test)")
    parser.add_argument("-o", "--output", type=Path, default=DATA_FILE, help=f"where to write (default {DATA_FILE})")
    args = parser.parse_args(argv)
    data = measure(quick=args.quick)
    args.output.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    held = data["held_out"]
    wrong = sum(r["heard"] != r["said"] for r in held)
    print(f"{len(held)} held-out clips ({wrong} not heard exactly), {len(data['calibration'])} calibration clips "
          f"-> {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
