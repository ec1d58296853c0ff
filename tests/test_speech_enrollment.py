"""Voice enrollment: recordings of known sentences → an MLLR voice profile that PocketSphinx loads.

The recordings are committed (``tests/data/speech/enroll``: espeak-ng en-us+m3 at 160 wpm, a development voice
that neither the calibration nor the benchmark's held-out set uses), so these run without a synthesizer.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from teachbot.cli import main
from teachbot.hardware.audio.speaker_adaptation import (AdaptationError, MllrTransform, dynamic_features,
                                                        read_transform)

SPEECH = Path(__file__).resolve().parent / "data" / "speech"
ENROLL = SPEECH / "enroll"


def test_dynamic_features_of_a_ramp_are_its_slope():
    cep = np.tile(np.arange(10, dtype=np.float32)[:, None], (1, 13))  # c[t] = t in every dimension
    f = dynamic_features(cep)
    assert f.shape == (10, 39)
    assert np.allclose(f[:, 0], np.arange(10) - 4.5)  # the utterance mean removed
    assert np.allclose(f[3:7, 13:26], 4.0)  # c[t+2] - c[t-2]
    assert np.allclose(f[3:7, 26:], 0.0)  # (c[t+3] - c[t-1]) - (c[t+1] - c[t-3]) on a straight line
    assert np.allclose(f[0, 13], 2.0)  # the first frame repeated before the start: c[2] - c[0]


def test_a_transform_file_reads_back_and_a_damaged_one_is_refused(tmp_path):
    rng = np.random.default_rng(3)
    t = MllrTransform(np.eye(13)[None].repeat(3, axis=0) + 0.01 * rng.normal(size=(3, 13, 13)),
                      rng.normal(size=(3, 13)), frames=2000)
    path = t.write(tmp_path / "voice.mllr")
    back = read_transform(path)
    assert np.allclose(back.A, t.A, atol=1e-6) and np.allclose(back.b, t.b, atol=1e-6)
    lines = path.read_text().splitlines()
    assert lines[:3] == ["1", "3", "13"] and len(lines) == 2 + 3 * 16
    for damaged in ("", "garbage\n", "\n".join(lines[:-1]) + "\n", path.read_text().replace(lines[5].split()[0], "nan", 1),
                    "\n".join(lines + ["1.0"]) + "\n"):
        (tmp_path / "bad.mllr").write_text(damaged)
        with pytest.raises(AdaptationError, match="not a voice profile"):
            read_transform(tmp_path / "bad.mllr")


def test_the_enrollment_sentences_are_known_words_and_no_command():
    from teachbot import intents as I
    from teachbot.grammar import load_grammar
    from teachbot.speech.enrollment import ENROLLMENT_SENTENCES, Enrollment

    grammar = load_grammar()
    enrollment = Enrollment()
    assert len(ENROLLMENT_SENTENCES) >= 20
    for sentence in ENROLLMENT_SENTENCES:
        assert enrollment.missing_words(sentence) == [], sentence
        assert isinstance(grammar.parse(sentence), I.Unparsed), sentence


def _listen(capsys, clip: str, stage: str, *extra: str) -> str:
    assert main(["listen", str(SPEECH / clip), "--stage", stage, *extra]) == 0
    return capsys.readouterr().out.splitlines()[0]


def test_enroll_learns_the_voice_and_the_profile_is_heard_with(tmp_path, capsys):
    profile = tmp_path / "profiles" / "me.mllr"
    assert main(["enroll", str(ENROLL), "-o", str(profile)]) == 0
    out = capsys.readouterr().out
    assert "fits your recordings better" in out, out
    used = int(out.split("Learned your voice from ")[1].split()[0])
    assert used >= 10  # of the 14 recordings
    transform = read_transform(profile)
    assert not np.allclose(transform.A, np.eye(13)[None])  # it moved the model
    # two development clips of the same voice that the unadapted model does not hear (issue 15's list)
    assert _listen(capsys, "its_main_color_should_be_green__en_us_m3_160.flac", "background",
                   "--voice-profile", str(profile)) == "its main color should be green"
    assert _listen(capsys, "next_subtask__en_us_m3_160.flac", "stepwise",
                   "--voice-profile", str(profile)) == "next subtask"


def test_enroll_skips_a_recording_of_another_sentence_and_refuses_too_little_speech(tmp_path, capsys):
    folder = tmp_path / "rec"
    folder.mkdir()
    listing = (ENROLL / "sentences.txt").read_text().splitlines()
    for line in listing:
        shutil.copy(ENROLL / line.split("\t")[0], folder)
    wrong = listing[:]
    wrong[0] = wrong[0].split("\t")[0] + "\tthe children are playing outside in the garden"
    (folder / "sentences.txt").write_text("\n".join(wrong) + "\n")
    assert main(["enroll", str(folder), "-o", str(tmp_path / "a.mllr")]) == 0
    assert "skipped 00.flac: it does not sound like 'the children are playing outside in the garden'" \
        in capsys.readouterr().out

    (folder / "sentences.txt").write_text("\n".join(listing[:3]) + "\n")
    assert main(["enroll", str(folder), "-o", str(tmp_path / "b.mllr")]) == 2
    err = capsys.readouterr().err
    assert "too little speech" in err and "Traceback" not in err
    assert not (tmp_path / "b.mllr").exists()


def test_enroll_answers_bad_input_in_one_sentence(tmp_path, capsys):
    assert main(["enroll", str(tmp_path), "-o", str(tmp_path / "p.mllr")]) == 2
    assert "has no sentences.txt" in capsys.readouterr().err
    (tmp_path / "sentences.txt").write_text("just one column\n")
    assert main(["enroll", str(tmp_path), "-o", str(tmp_path / "p.mllr")]) == 2
    assert "line 1" in capsys.readouterr().err
    (tmp_path / "sentences.txt").write_text("missing.wav\thello there\n")
    assert main(["enroll", str(tmp_path), "-o", str(tmp_path / "p.mllr")]) == 2
    captured = capsys.readouterr()
    assert "skipped missing.wav" in captured.out and "too little speech" in captured.err
    other = tmp_path / "notes.txt"
    other.write_text("my notes\n")
    assert main(["enroll", str(ENROLL), "-o", str(other)]) == 2
    assert "is not a voice profile; it is left as it is" in capsys.readouterr().err
    assert other.read_text() == "my notes\n"
    assert main(["enroll"]) == 2
    assert "teachbot enroll DIR -o FILE" in capsys.readouterr().err
    assert main(["enroll", "--sentences"]) == 0
    assert "please open your hand slowly and wait for me" in capsys.readouterr().out


def test_a_damaged_or_missing_voice_profile_is_one_sentence(tmp_path, capsys):
    bad = tmp_path / "bad.mllr"
    bad.write_text("1\n3\n13\n0.5\n")
    clip = str(SPEECH / "next_subtask__en_us_m3_160.flac")
    assert main(["listen", clip, "--voice-profile", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "is not a voice profile teachbot can use" in err and "Traceback" not in err
    assert main(["listen", clip, "--voice-profile", str(tmp_path / "none.mllr")]) == 2
    assert "make one with 'teachbot enroll'" in capsys.readouterr().err
    profile = MllrTransform(np.eye(13)[None].repeat(3, axis=0), np.zeros((3, 13)), frames=0).write(tmp_path / "id.mllr")
    (tmp_path / "vosk").mkdir()
    assert main(["listen", clip, "--voice-profile", str(profile), "--vosk-model", str(tmp_path / "vosk")]) == 2
    assert "not Vosk's" in capsys.readouterr().err


def test_sentences_asked_for_and_heard_through_the_listener_are_learned_from(tmp_path):
    """The microphone path (``teachbot enroll --microphone``) with each answer played from a file through the same
    listener: the endpointer cuts it, the recorder keeps it, the enrollment aligns it."""
    from teachbot.hardware.audio.microphone import WavFileSource
    from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS
    from teachbot.speech.enrollment import Enrollment, record_sentences

    listing = [line.split("\t") for line in (ENROLL / "sentences.txt").read_text().splitlines()]
    file_of = {sentence: ENROLL / name for name, sentence in listing}
    said: list[str] = []

    def open_source():  # the teacher answers the sentence last asked for, but the second one first wrongly
        asked = said[-1].split('"')[1]
        wrong = asked == listing[1][1] and said[-1].startswith("Please say")
        path = SPEECH / "what_is_the_weather_like_today__en_us_170.flac" if wrong else file_of[asked]
        return WavFileSource(path, trailing_silence_s=1.0, noise_floor_dbfs=MIC_FLOOR_DBFS, seed=len(said))

    enrollment = Enrollment(min_frames=300)
    record_sentences(open_source, [s for _, s in listing], enrollment, said.append)
    assert said[2] == "That did not sound like the sentence." and said[3].startswith("Once more, please")
    result = enrollment.finish(tmp_path / "me.mllr")
    assert result.used >= 10 and result.fit_after > result.fit_before
    assert read_transform(result.profile).A.shape == (3, 13, 13)


def test_enroll_from_the_microphone_says_when_there_is_none(tmp_path, capsys, monkeypatch):
    from teachbot.hardware.audio.base import AudioUnavailable
    from teachbot.hardware.audio.microphone import SoundDeviceSource

    def no_microphone(device=None):
        raise AudioUnavailable("no microphone is available (no device); type instead.")

    monkeypatch.setattr(SoundDeviceSource, "check", staticmethod(no_microphone))
    assert main(["enroll", "--microphone", "-o", str(tmp_path / "me.mllr")]) == 2
    assert "no microphone is available" in capsys.readouterr().err
    assert not (tmp_path / "me.mllr").exists()


def test_a_recognizer_with_a_profile_judges_with_the_thresholds_chosen_for_enrolled_voices(tmp_path):
    from teachbot.hardware.audio import make_recognizer
    from teachbot.hardware.audio.pocketsphinx_engine import DEFAULT_MIN_SCORE_BY_SNR, ENROLLED_MIN_SCORE_BY_SNR

    profile = MllrTransform(np.eye(13)[None].repeat(3, axis=0), np.zeros((3, 13)), frames=0).write(tmp_path / "p.mllr")
    assert make_recognizer(environ={}).config.min_score_by_snr == DEFAULT_MIN_SCORE_BY_SNR
    enrolled = make_recognizer(environ={"TEACHBOT_VOICE_PROFILE": str(profile)})
    assert enrolled.config.voice_profile == str(profile)
    assert enrolled.config.min_score_by_snr == ENROLLED_MIN_SCORE_BY_SNR != DEFAULT_MIN_SCORE_BY_SNR
