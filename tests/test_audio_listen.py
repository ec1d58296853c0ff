"""`teachbot listen` on clips, and the asr benchmark's contract (on a tiny corpus)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from teachbot.cli import main
from teachbot.hardware.audio.signal import Clip, write_wav
from test_audio_support import recorded_wav, spoken


@pytest.mark.parametrize("text,stage,voice,intent", [
    ("move more left", "practice", ("en-us", 150), "feedback"),
    ("the next subtask is grasp knife", "stepwise", ("en-us", 150), "next_subtask"),
    ("teleoperation system follow me", "demonstration", ("en-us+f3", 170), "follow"),
    ("next step", "demonstration", ("en-gb", 165), "cue"),
])
def test_listen_prints_words_then_intent(tmp_path, capsys, text, stage, voice, intent):
    path = recorded_wav(tmp_path / "clip.wav", text, *voice)  # raw TTS, digital silence and all
    assert main(["listen", str(path), "--stage", stage]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == text
    assert lines[1].split()[0] == intent


def test_listen_on_a_noisy_clip(tmp_path, capsys):
    """At 20 dB SNR the stage grammar made from the typed grammar (where "faster" alone is a command) hears this
    clip as "faster" (``teachbot bench asr`` measures how often such things happen): what is checked here is
    that the two lines agree and that what was heard is a practice utterance."""
    from teachbot.grammar import load_grammar
    from teachbot.speech.understanding import describe_intent
    from teachbot.stages.machine import accepted_families

    path = write_wav(tmp_path / "noisy.wav", spoken("turn more down", "en-us", 175, snr_db=20.0))
    assert main(["listen", str(path), "--stage", "practice"]) == 0
    lines = capsys.readouterr().out.splitlines()
    intent = load_grammar().parse(lines[0]) if lines[0] else None
    assert lines[1] == describe_intent(intent)
    assert intent is None or intent.family in accepted_families()["practice"]


def test_listen_with_nothing_said_prints_an_empty_first_line(tmp_path, capsys):
    path = write_wav(tmp_path / "quiet.wav", Clip(np.zeros(24000, dtype=np.int16), 16000))
    assert main(["listen", str(path)]) == 0
    lines = capsys.readouterr().out.split("\n")
    assert lines[0] == "" and lines[1] == "none"


def test_listen_missing_file_is_one_line(capsys):
    assert main(["listen", "/no/such/clip.wav"]) == 2
    err = capsys.readouterr().err
    assert "clip.wav" in err and len(err.strip().splitlines()) == 1


def test_bench_asr_quick_keeps_calibration_and_held_out_apart(capsys):
    import shutil

    code = main(["bench", "asr", "--quick", "--json"])
    captured = capsys.readouterr()
    if not (shutil.which("espeak-ng") and shutil.which("flite")):  # it synthesizes its clips: say what it needs
        assert code != 0 and json.loads(captured.out)["error"].count(".") >= 1
        assert "espeak-ng" in captured.out or "flite" in captured.out
        return
    assert code == 0
    result = json.loads(captured.out)
    assert captured.out.count("\n") == 1  # exactly one JSON object
    for key in ("intent_accuracy", "sentence_accuracy", "oog_rejection", "rtf", "latency_last_sample_ms",
                "latency_end_of_speech_ms", "calibration", "held_out", "yes_no"):
        assert key in result
    cal, held = result["calibration"], result["held_out"]
    for block in (cal, held):
        for key in ("intent_accuracy", "sentence_accuracy", "oog_rejection", "per_voice", "per_stage"):
            assert key in block
    assert result["intent_accuracy"] == held["intent_accuracy"]  # the top level is the held-out figure
    assert not set(cal["per_voice"]) & set(held["per_voice"])  # no voice on both sides
    assert held["oog_clips"] >= 1 and held["in_grammar_clips"] >= 1
    assert 0.0 <= held["intent_accuracy"] <= 1.0 and result["rtf"] > 0.0
    assert held["noise"]["seconds"] > 0 and held["babble"]["seconds"] > 0
    assert cal["babble"]["seconds"] > 0  # the overheard-speech rule's own babble, reported on the calibration side
    assert held["refused_for_speech_outside_words"] >= held["refused_for_speech_outside_words_heard_right"] >= 0
    assert result["yes_no"]["opportunities"] >= held["oog_clips"]
    # one voice a session, then enrolled first: the same clips, one enrollment for the voice
    session, enrolled = held["session"], held["enrolled"]
    assert session["clips"] == enrolled["clips"] >= 1 and set(session["per_voice"]) == set(enrolled["per_voice"])
    assert {k.split("/")[0] for k in enrolled["enrollment"]} == set(enrolled["per_voice"]) <= set(held["per_voice"])
    assert any("failed" not in learned for learned in enrolled["enrollment"].values())
    for learned in enrolled["enrollment"].values():
        if "failed" in learned:  # too little speech aligned in a noisy room: said, and heard without a profile
            assert "too little speech" in learned["failed"]
            continue
        assert learned["recordings_used"] >= 1 and learned["speech_s"] > 0
        assert learned["fit_after"] > learned["fit_before"]  # the profile fits the voice's recordings better
    assert result["enrolled_intent_accuracy"] == enrolled["intent_accuracy"]
    assert "asr" in captured.err
    from teachbot.bench.asr import report

    text = report(result)
    assert "calibration" in text and "held out" in text and "95 %" in text
    assert "enrolled first" in text


def test_held_out_voices_and_sentences_are_not_the_calibrations():
    from teachbot.bench.asr import APPENDIX_A1, HELD_OUT_OOG, HELD_OUT_VOICES
    from teachbot.speech.evaluation import CORPUS, OUT_OF_GRAMMAR, VOICES

    assert {engine for engine, _ in HELD_OUT_VOICES} == {"flite", "espeak-ng"}
    assert {"awb", "rms", "slt", "kal16"} <= {voice for engine, voice in HELD_OUT_VOICES if engine == "flite"}
    assert not {voice for _, voice in HELD_OUT_VOICES} & {v.voice for v in VOICES}
    corpus = {s for group in CORPUS.values() for s in group}
    assert not corpus & {s for group in APPENDIX_A1.values() for s in group}
    assert not set(OUT_OF_GRAMMAR) & set(HELD_OUT_OOG)


def test_voice_side_hears_names_taught_after_it_started():
    from teachbot.grammar import load_grammar
    from teachbot.voice_side import VoiceSide

    grammar = load_grammar()
    side = VoiceSide()
    speech = side._speech_for(grammar, ["pick up knife"])
    speech.set_stage("stepwise")
    assert speech.recognizer.accepts("the next subtask is pick up knife")
    assert not speech.recognizer.accepts("the next subtask is grasp bottle")
    assert side._speech_for(grammar, ["pick up knife", "Grasp  Bottle"]) is speech  # same input, names added
    assert speech.recognizer.accepts("the next subtask is grasp bottle")


def test_listen_prints_nothing_for_a_yes_without_its_margin(tmp_path, capsys, monkeypatch):
    """A "yes" that passes the recognizer's threshold by less than the confirmation margin is refused by the
    understanding, and `listen` shows what the dialogue would take: nothing."""
    from teachbot.hardware.audio import microphone
    from teachbot.hardware.audio.base import Recognition
    from teachbot.speech.understanding import DEFAULT_CONFIRMATION

    path = write_wav(tmp_path / "quiet.wav", Clip(np.zeros(16000, dtype=np.int16), 16000))
    margin = DEFAULT_CONFIRMATION.min_margin
    thin = Recognition(text="yes", score=-0.0030, hypothesis="yes", threshold=-0.0030 - margin / 2, word_share=0.5)
    monkeypatch.setattr(microphone, "recognize_file", lambda *a, **k: thin)
    assert main(["listen", str(path), "--stage", "introduction"]) == 0
    assert capsys.readouterr().out.split("\n")[:2] == ["", "none"]
    sure = Recognition(text="yes", score=-0.0030, hypothesis="yes", threshold=-0.0030 - 2 * margin, word_share=0.5)
    monkeypatch.setattr(microphone, "recognize_file", lambda *a, **k: sure)
    assert main(["listen", str(path), "--stage", "introduction"]) == 0
    assert capsys.readouterr().out.split("\n")[:2] == ["yes", "yes"]
