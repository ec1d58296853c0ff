"""Never a crash on audio: every kind of WAV file, clips that end mid-word, silence, ten minutes, bad blocks.

The files are written here with numpy, the standard library's ``wave`` and ``soundfile`` (float samples, which
``wave`` cannot write), from committed speech clips (``tests/data/speech``).
"""

from __future__ import annotations

import tracemalloc
import wave

import numpy as np
import pytest
import soundfile

from teachbot.cli import main
from teachbot.hardware.audio.base import AudioError
from teachbot.hardware.audio.microphone import Listener, WavFileSource, recognize_file
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxRecognizer
from teachbot.hardware.audio.signal import Clip, add_noise_floor, pad, read_wav, resample, stream_wav
from test_audio_support import SMALL_JSGF, recorded, spoken


@pytest.fixture(scope="module")
def small() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer()  # the default rejection threshold: a wrong format must not slip through
    rec.set_grammar(SMALL_JSGF)
    return rec


def _sentence(rate: int) -> np.ndarray:
    """"hello robot" with a quiet room around it, at ``rate`` Hz, as floats in [-1, 1)."""
    clip = add_noise_floor(pad(recorded("hello robot"), 0.4, 0.6), -50.0, seed=4)
    return resample(clip, rate).samples.astype(np.float64) / 32768.0


def _write_pcm(path, x: np.ndarray, rate: int, width: int, channels: int = 1):
    """A PCM WAV of ``width`` bytes per sample through the standard library."""
    if channels > 1:
        x = np.repeat(x[:, None], channels, axis=1) * np.linspace(1.0, 0.6, channels)[None, :]
    scaled = np.clip(np.round(x * (1 << (8 * width - 1))), -(1 << (8 * width - 1)), (1 << (8 * width - 1)) - 1)
    ints = scaled.astype(np.int64).reshape(-1)
    if width == 1:
        raw = (ints + 128).astype(np.uint8).tobytes()
    else:
        raw = b"".join(int(v).to_bytes(width, "little", signed=True) for v in ints) if width == 3 else \
            ints.astype(f"<i{width}").tobytes()
    with wave.open(str(path), "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(raw)
    return path


@pytest.mark.parametrize("width,rate,channels", [
    (2, 16000, 1), (1, 16000, 1), (3, 16000, 1), (4, 16000, 1), (2, 22050, 1), (2, 32000, 1), (2, 44100, 2),
    (2, 48000, 2), (3, 96000, 1), (2, 11025, 1),
])
def test_every_pcm_kind_is_heard(tmp_path, small, width, rate, channels):
    path = _write_pcm(tmp_path / "clip.wav", _sentence(rate), rate, width, channels)
    assert recognize_file(small, path).text == "hello robot"


@pytest.mark.parametrize("subtype", ["FLOAT", "DOUBLE"])
def test_float_wav_files_are_heard(tmp_path, small, subtype):
    path = tmp_path / "float.wav"
    soundfile.write(str(path), np.stack([_sentence(44100)] * 2, axis=1), 44100, subtype=subtype)
    assert recognize_file(small, path).text == "hello robot"


def test_eight_khz_telephone_audio_gives_a_result(tmp_path, small):
    """Half the recognizer's bandwidth is missing: whatever it makes of it, it is an answer, not a crash."""
    result = recognize_file(small, _write_pcm(tmp_path / "phone.wav", _sentence(8000), 8000, 2))
    assert result.text is None or small.accepts(result.text)  # rejected, or a sentence of the grammar


def test_silent_empty_and_tiny_files_give_no_speech(tmp_path, small):
    for name, samples in (("silent.wav", np.zeros(48000)), ("empty.wav", np.zeros(0)), ("tiny.wav", np.ones(7) * .1)):
        result = recognize_file(small, _write_pcm(tmp_path / name, samples, 16000, 2))
        assert result.text is None and result.rejected in ("no_speech", "no_hypothesis")


def test_files_that_are_not_audio_are_one_clear_sentence(tmp_path, small, capsys):
    garbage = tmp_path / "garbage.wav"
    garbage.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    truncated = tmp_path / "truncated.wav"
    full = _write_pcm(tmp_path / "full.wav", _sentence(16000), 16000, 2).read_bytes()
    truncated.write_bytes(full[:30])  # the header cut short
    for path in (garbage, truncated, tmp_path / "missing.wav"):
        with pytest.raises(AudioError) as info:
            recognize_file(small, path)
        assert path.name in str(info.value) and "\n" not in str(info.value)
        assert main(["listen", str(path)]) == 2
        err = capsys.readouterr().err
        assert path.name in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_clip_that_ends_mid_word_without_silence(tmp_path, capsys):
    """The issue's crash: a 32 kHz recording that stops while the speaker is still talking (no trailing silence)
    made the endpointer raise IndexError at the end of the stream."""
    clip = recorded("the next segment should belong to grasp knife", "en-us+m3", 160)
    cut = Clip(clip.samples[: int(0.8 * len(clip.samples))], clip.rate)
    samples = resample(add_noise_floor(pad(cut, 0.4, 0.0), -50.0, seed=2), 32000).samples
    path = tmp_path / "cut.wav"
    soundfile.write(str(path), samples, 32000, subtype="PCM_16")
    assert main(["listen", str(path), "--stage", "learning"]) == 0
    lines = capsys.readouterr().out.split("\n")
    assert len(lines) >= 2 and lines[1]  # words (maybe none) then an intent (maybe none)


def test_the_listener_ends_a_stream_that_stops_in_speech_on_a_frame_boundary():
    """The stream ends in speech with nothing left over past the last whole frame (the case that raised)."""
    loud = np.random.default_rng(1).normal(0, 6000, 16000 * 2)
    clip = Clip(np.concatenate([np.zeros(8000), loud])[: 480 * 83].astype(np.int16), 16000)
    clip = add_noise_floor(clip, -50.0)
    assert len(clip.samples) % 480 == 0
    listener = Listener(_Counting())
    heard = list(listener.utterances(WavFileSource(clip)))
    assert len(heard) == 1 and heard[0].end_s == pytest.approx(len(clip.samples) / 16000)
    assert listener.errors == 0


class _Counting:
    """Recognizes nothing; counts what it is fed (the endpointer is what is tested)."""

    sample_rate = 16000
    active_grammar = "main"

    def __init__(self, fail_on: int | None = None):
        self.fed = 0
        self.fail_on = fail_on

    def use(self, name):
        pass

    def start(self):
        pass

    def feed(self, data):
        self.fed += 1
        if self.fed == self.fail_on:
            raise RuntimeError("the engine choked on this buffer")

    def finish(self):
        from teachbot.hardware.audio.base import Recognition

        return Recognition(text=None, rejected="no_hypothesis")


class _Flaky:
    """The real recognizer, except that one chosen ``feed`` raises (an engine error on one buffer)."""

    def __init__(self, inner, fail_on: int):
        self.inner, self.fail_on, self.fed = inner, fail_on, 0
        self.sample_rate = inner.sample_rate

    def __getattr__(self, name):
        return getattr(self.inner, name)

    @property
    def active_grammar(self):
        return self.inner.active_grammar

    def feed(self, data):
        self.fed += 1
        if self.fed == self.fail_on:
            raise RuntimeError("the engine choked on this buffer")
        self.inner.feed(data)


class _Blocks:
    sample_rate = 16000

    def __init__(self, blocks):
        self._blocks = blocks

    def blocks(self):
        yield from self._blocks

    def close(self):
        pass


def test_the_listener_keeps_going_after_bad_blocks(small):
    first = spoken("hello robot").to_bytes()
    second = spoken("stop the robot", "en-gb-x-rp", 200).to_bytes()
    blocks = [first[i:i + 962] for i in range(0, len(first), 962)]  # blocks that split the endpointer's frames
    blocks += ["not audio", None, b"\x01\x02\x03", np.frombuffer(second, dtype="<i2")]
    listener = Listener(small)
    heard = [h.recognition.text for h in listener.utterances(_Blocks(blocks))]
    assert heard == ["hello robot", "stop the robot"]
    assert listener.errors == 3 and isinstance(listener.last_error, ValueError)


def test_an_engine_error_loses_one_utterance_not_the_stream(small):
    audio = spoken("emergency stop").to_bytes() + spoken("hello robot").to_bytes()
    flaky = _Flaky(small, fail_on=5)
    listener = Listener(flaky)
    heard = [h.recognition.text for h in listener.utterances(WavFileSource(Clip(np.frombuffer(audio, "<i2"), 16000)))]
    assert heard == ["hello robot"]  # the first utterance was lost with its buffer, the second is whole
    assert listener.errors == 1 and "choked" in str(listener.last_error)


def test_the_voice_side_listens_on_after_a_bad_block(tmp_path):
    """The REPL's listening loop (``VoiceSide.listen``) over a source with a bad block in it."""
    from teachbot.grammar import load_grammar
    from teachbot.voice_side import VoiceSide

    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()  # as the dialogue sets them
    side = VoiceSide()
    first = spoken("hello robot").to_bytes()
    second = spoken("stop the robot", "en-gb-x-rp", 200).to_bytes()
    source = _Blocks([first, b"\x01", "garbage", second])
    intents = list(side.listen(lambda: (grammar, "greeting", []), source=source))
    assert [type(i).__name__ for i in intents] == ["Greeting", "Stop"]
    assert side.listener.errors == 2


def test_ten_minutes_are_read_in_bounded_memory(tmp_path, small):
    """Ten minutes of a quiet room and then a sentence: heard, and the memory used stays far under the size of
    the file (it is streamed, not read whole)."""
    rate = 16000
    path = tmp_path / "long.wav"
    rng = np.random.default_rng(5)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        for _ in range(600):
            w.writeframes(np.round(rng.normal(0, 32768 * 10 ** (-50 / 20), rate)).astype("<i2").tobytes())
        w.writeframes(spoken("emergency stop").to_bytes())
    size = path.stat().st_size
    assert size > 19_000_000
    tracemalloc.start()
    try:
        result = recognize_file(small, path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert result.text == "emergency stop"
    assert peak < size / 4


def test_streaming_a_file_gives_the_whole_clip_resampled(tmp_path):
    x = _sentence(44100)
    path = tmp_path / "clip.wav"
    soundfile.write(str(path), x, 44100, subtype="PCM_24")
    streamed = np.concatenate(list(stream_wav(path, 16000, block_s=0.1)))
    whole = resample(read_wav(path), 16000).samples
    assert abs(len(streamed) - len(whole)) <= 2
    n = min(len(streamed), len(whole))
    assert np.corrcoef(streamed[:n].astype(float), whole[:n].astype(float))[0, 1] > 0.99
