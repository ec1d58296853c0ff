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
    path = write_wav(tmp_path / "noisy.wav", spoken("turn more down", "en-gb", 185, snr_db=20.0))
    assert main(["listen", str(path), "--stage", "practice"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "turn more down"
    assert lines[1].startswith("feedback") and "direction=down" in lines[1]


def test_listen_with_nothing_said_prints_an_empty_first_line(tmp_path, capsys):
    path = write_wav(tmp_path / "quiet.wav", Clip(np.zeros(24000, dtype=np.int16), 16000))
    assert main(["listen", str(path)]) == 0
    lines = capsys.readouterr().out.split("\n")
    assert lines[0] == "" and lines[1] == "none"


def test_listen_missing_file_is_one_line(capsys):
    assert main(["listen", "/no/such/clip.wav"]) == 2
    err = capsys.readouterr().err
    assert "clip.wav" in err and len(err.strip().splitlines()) == 1


def test_bench_asr_keys_on_a_tiny_corpus(monkeypatch, capsys):
    from teachbot.hardware.audio import evaluation

    monkeypatch.setattr(evaluation, "CORPUS", {"practice": ("move more left",)})
    monkeypatch.setattr(evaluation, "OUT_OF_GRAMMAR", ("what is the weather like today",))
    monkeypatch.setenv("TEACHBOT_BENCH_QUICK", "1")
    assert main(["bench", "asr", "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    for key in ("intent_accuracy", "sentence_accuracy", "oog_rejection", "rtf", "latency_last_sample_ms",
                "latency_end_of_speech_ms"):
        assert key in result
    assert result["in_grammar_clips"] == 2 and result["oog_clips"] == 2
    assert 0.0 <= result["intent_accuracy"] <= 1.0 and result["rtf"] > 0.0
    assert result["latency_end_of_speech_ms"] > result["latency_last_sample_ms"] > 0.0
    assert "asr:" in captured.err
    from teachbot.bench.asr import report

    text = report(result)
    assert "intent accuracy" in text and "95 %" in text
    assert result["held_out"] is None  # quick: no held-out voices
    result["held_out"] = {"voices": ["en-us@140"], "intent_accuracy": 0.9, "sentence_accuracy": 0.85,
                          "oog_rejection": 0.95, "clips": 4,
                          "per_condition": {"en-us@140/floor": {"n": 1, "intent_accuracy": 1.0,
                                                                "sentence_accuracy": 1.0}}}
    text = report(result)
    assert "held-out voices (en-us@140" in text and "en-us@140/floor" in text


def test_held_out_voices_are_neither_bench_nor_calibration_voices():
    from teachbot.hardware.audio.evaluation import BENCH_VOICES, HELD_OUT_VOICES, VOICES

    assert HELD_OUT_VOICES and not set(HELD_OUT_VOICES) & (set(VOICES) | set(BENCH_VOICES))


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
