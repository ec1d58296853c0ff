"""Speech out: espeak-ng and pyttsx3 synthesis to WAV, the speaker's state, silent fallback."""

from __future__ import annotations

import threading

import pytest

from teachbot.hardware.audio import Speaker, make_speaker
from teachbot.hardware.audio.microphone import recognize_file
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
from teachbot.hardware.audio.signal import read_wav
from teachbot.hardware.audio.tts import (AudioSpeaker, EspeakSynthesizer, NullOutput, Pyttsx3Synthesizer,
                                         SilentSpeaker, VoiceSpec, synthesize_to_wav)
from test_audio_support import SMALL_JSGF, RecordedSynthesizer


@pytest.fixture(scope="module")
def recognizer() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    rec.set_grammar(SMALL_JSGF)
    return rec


def test_espeak_wav_rates_change_duration(tmp_path):
    """Where espeak-ng is not installed (a machine with only Python) the answer is one clear sentence."""
    import shutil

    from teachbot.hardware.audio import AudioUnavailable

    if shutil.which("espeak-ng") is None and shutil.which("espeak") is None:
        with pytest.raises(AudioUnavailable, match="espeak-ng"):
            synthesize_to_wav("the task has three subtasks", tmp_path / "slow.wav", VoiceSpec("en-us", 120))
        return
    slow = read_wav(synthesize_to_wav("the task has three subtasks", tmp_path / "slow.wav", VoiceSpec("en-us", 120)))
    fast = read_wav(synthesize_to_wav("the task has three subtasks", tmp_path / "fast.wav", VoiceSpec("en-us", 240)))
    assert slow.rate == 22050 and slow.seconds > 1.4 * fast.seconds


def _pyttsx3_or_its_message(spec):
    """pyttsx3, or (on a machine without libespeak-ng) the one sentence it gives instead: checked here."""
    from teachbot.hardware.audio import AudioUnavailable

    try:
        return Pyttsx3Synthesizer(spec)
    except AudioUnavailable as exc:
        assert "espeak-ng" in str(exc) and "\n" not in str(exc)
        return None


def test_pyttsx3_saves_without_printing_and_keeps_working(tmp_path, capsys, recognizer):
    synth = _pyttsx3_or_its_message(VoiceSpec("en-us", 160))
    if synth is None:
        return
    first = synth.to_wav("hello robot", tmp_path / "one.wav")
    second = synth.to_wav("stop the robot", tmp_path / "two.wav")
    out = capsys.readouterr().out
    assert "Audio saved" not in out and out.strip() == ""
    assert recognize_file(recognizer, first).text == "hello robot"
    assert recognize_file(recognizer, second).text == "stop the robot"  # the second save wrote its own file


def test_pyttsx3_voice_and_rate_are_applied(tmp_path):
    synth_a = _pyttsx3_or_its_message(VoiceSpec("en-us", 120))
    if synth_a is None:
        return
    a = synth_a.synthesize("good morning robot")
    b = Pyttsx3Synthesizer(VoiceSpec("en-us", 240)).synthesize("good morning robot")
    assert a.seconds > 1.4 * b.seconds


def test_no_audio_device_gives_a_silent_speaker_and_one_line():
    speaker, note = make_speaker()
    assert isinstance(speaker, Speaker)
    assert isinstance(speaker, SilentSpeaker)  # this machine has no sound card
    assert note and "\n" not in note and "printed" in note
    speaker.speak("hello")
    assert not speaker.is_speaking and speaker.wait(0.1)
    quiet, none = make_speaker(text_only=True)
    assert isinstance(quiet, SilentSpeaker) and none is None


def test_speaker_state_stop_and_queue():
    played: list[float] = []

    class Recording(NullOutput):
        def play(self, clip, stop: threading.Event) -> None:
            played.append(clip.seconds)
            super().play(clip, stop)

    class Lengthy:
        """Committed speech, as long as the line (0.07 s a letter): the speaker is tested, not a synthesizer."""

        def synthesize(self, text):
            return RecordedSynthesizer(seconds=0.07 * len(text)).synthesize(text)

    speaker = AudioSpeaker(Lengthy(), Recording())
    try:
        assert not speaker.is_speaking
        speaker.speak("This is the first line, and it is long enough to be interrupted by the teacher.")
        speaker.speak("This second line is dropped by stop.")
        assert speaker.is_speaking
        assert not speaker.wait(0.3)
        speaker.stop()
        assert speaker.wait(2.0) and not speaker.is_speaking
        assert len(played) <= 1
        speaker.speak("Short.")
        assert speaker.wait(5.0)
        assert played[-1] < 1.5
    finally:
        speaker.close()


def test_missing_espeak_is_a_clear_message(monkeypatch):
    import shutil

    from teachbot.hardware.audio import AudioUnavailable

    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(AudioUnavailable, match="espeak-ng"):
        EspeakSynthesizer()


def test_a_recorded_clip_stands_in_for_a_synthesizer_that_is_not_installed(tmp_path, monkeypatch):
    """With ``TEACHBOT_SYNTH_RECORDINGS`` naming a folder, espeak-ng and flite read a clip recorded for exactly that
    voice, rate and text instead of running; without the program, a text nobody recorded says what is missing."""
    import shutil

    import numpy as np
    import soundfile

    from teachbot.hardware.audio import tts
    from teachbot.hardware.audio.base import AudioUnavailable

    monkeypatch.setattr(shutil, "which", lambda name: None)  # neither program is installed
    monkeypatch.setenv(tts.RECORDINGS_ENV, str(tmp_path))
    spec = tts.VoiceSpec("slt", 140)
    tone = (8000 * np.sin(np.arange(16000) * 2 * np.pi * 220 / 16000)).astype(np.int16)
    soundfile.write(str(tts.recording_path(tmp_path, "flite", spec, "hello robot")), tone, 16000, format="FLAC")
    clip = tts.FliteSynthesizer(spec).synthesize("hello robot")
    assert clip.rate == 16000 and np.array_equal(clip.samples, tone)
    with pytest.raises(AudioUnavailable, match="flite is not installed.*no recording"):
        tts.FliteSynthesizer(spec).synthesize("good morning robot")
    with pytest.raises(AudioUnavailable, match="recording"):
        tts.FliteSynthesizer(tts.VoiceSpec("slt", 150)).synthesize("hello robot")  # another rate: not that clip
    with pytest.raises(AudioUnavailable, match="espeak-ng is not installed"):
        tts.EspeakSynthesizer(tts.VoiceSpec("en-us", 150)).synthesize("hello robot")
    monkeypatch.delenv(tts.RECORDINGS_ENV)
    with pytest.raises(AudioUnavailable, match="flite is not installed"):
        tts.FliteSynthesizer(spec)  # no folder: as before, at once
