"""The listener: WAV files through the microphone's code path, endpointing, not listening to itself."""

from __future__ import annotations

import pytest

from teachbot.hardware.audio import AudioUnavailable
from teachbot.hardware.audio.microphone import Listener, SoundDeviceSource, WavFileSource
from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer
from teachbot.hardware.audio.signal import write_wav
from teachbot.hardware.audio.tts import AudioSpeaker, NullOutput
from test_audio_support import SMALL_JSGF, RecordedSynthesizer, joined, spoken

STOP_JSGF = "#JSGF V1.0;\ngrammar stop;\npublic <u> = stop | stop the robot | emergency stop;\n"


@pytest.fixture(scope="module")
def recognizer() -> PocketSphinxRecognizer:
    rec = PocketSphinxRecognizer(PocketSphinxConfig(min_score=None))
    rec.set_grammar(SMALL_JSGF, "main")
    rec.set_grammar(STOP_JSGF, "stop")
    return rec


def test_a_file_with_three_utterances_gives_three_in_order(tmp_path, recognizer):
    clip = joined(spoken("hello robot", lead_s=0.3), spoken("the subtask has three subtasks", "en-us+f3", 165),
                  spoken("stop following me", rate=190))
    path = write_wav(tmp_path / "three.wav", clip)
    heard = list(Listener(recognizer).utterances(WavFileSource(path)))
    assert [h.recognition.text for h in heard] == ["hello robot", "the subtask has three subtasks", "stop following me"]
    starts = [h.start_s for h in heard]
    assert starts == sorted(starts) and heard[0].start_s < 0.6
    for h in heard:
        assert h.start_s < h.end_s <= h.detected_s
        t = h.recognition.timings
        assert t.end_of_speech_s is not None and t.end_of_speech_s >= t.finalize_s


def test_realtime_pacing_gives_the_same_result(recognizer):
    source = WavFileSource(spoken("hello robot", lead_s=0.2, tail_s=0.5), realtime=True)
    heard = Listener(recognizer).listen_once(source)
    assert heard is not None and heard.recognition.text == "hello robot"


def test_while_speaking_only_stop_is_heard_and_it_stops_the_speaker(recognizer):
    speaker = AudioSpeaker(RecordedSynthesizer(), NullOutput())
    try:
        speaker.speak("I am going to say a rather long sentence now, so that the teacher has time to interrupt me "
                      "while I am still talking about the task and its subtasks.")
        assert speaker.wait(0.0) is False
        listener = Listener(recognizer, speaker=speaker, main_grammar="main", stop_grammar="stop")
        clip = joined(spoken("hello robot", lead_s=0.3), spoken("stop the robot", "en-gb-x-rp", 200))
        heard = list(listener.utterances(WavFileSource(clip)))
        assert [h.recognition.text for h in heard] == ["stop the robot"]
        assert heard[0].while_speaking and recognizer.accepts(heard[0].recognition.text, "stop")
        assert listener.dropped == 1
        assert speaker.wait(2.0) and not speaker.is_speaking
        after = list(listener.utterances(WavFileSource(spoken("hello robot"))))
        assert [h.recognition.text for h in after] == ["hello robot"]  # not speaking: the full grammar again
        assert after[0].recognition.grammar == "main"
    finally:
        speaker.close()


def test_silence_gives_no_utterance(recognizer):
    from teachbot.hardware.audio.signal import Clip, add_noise_floor
    import numpy as np

    quiet = add_noise_floor(Clip(np.zeros(32000, dtype=np.int16), 16000), -60.0)
    assert Listener(recognizer).listen_once(WavFileSource(quiet)) is None


def test_no_microphone_is_one_clear_sentence():
    with pytest.raises(AudioUnavailable) as info:
        SoundDeviceSource.check()
    message = str(info.value)
    assert "microphone" in message and "\n" not in message
    with pytest.raises(AudioUnavailable):
        next(iter(SoundDeviceSource().blocks()))


class _Recording:
    """A recognizer stand-in that keeps the audio it is fed."""

    sample_rate = 16000
    active_grammar = "main"

    def __init__(self):
        self.fed = b""

    def use(self, name):
        pass

    def start(self):
        self.fed = b""

    def feed(self, data):
        self.fed += data

    def finish(self):
        from teachbot.hardware.audio.base import Recognition

        return Recognition(text="x")

    def accepts(self, words, name=None):
        return True


def test_the_recognizer_also_hears_the_audio_before_the_detected_start():
    from teachbot.hardware.audio.microphone import EndpointerConfig

    clip = spoken("stop the robot", "en-gb-x-rp", 200, lead_s=1.0, tail_s=0.8)
    fed = {}
    for preroll in (0.0, 0.6):
        rec = _Recording()
        heard = Listener(rec, endpointer=EndpointerConfig(preroll_s=preroll)).listen_once(WavFileSource(clip))
        assert heard is not None
        fed[preroll] = rec.fed
        start = int(round((heard.start_s - preroll) * 16000))
        assert rec.fed[:3200] == clip.to_bytes()[2 * start:2 * start + 3200]  # it is the audio that was there
    assert (len(fed[0.6]) - len(fed[0.0])) / 2 / 16000 == pytest.approx(0.6, abs=0.001)
    assert fed[0.6].endswith(fed[0.0])


def test_talk_that_never_pauses_is_cut_into_utterances_of_at_most_the_longest_allowed(recognizer):
    """Two talkers without a pause for 40 s: the listener cuts it every 15 s (``max_utterance_s``) and goes on
    from the cut, rather than taking every following frame for a new utterance that began at the talk's start."""
    import numpy as np

    from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, Clip, add_noise_floor

    first = RecordedSynthesizer(40.0).synthesize("").samples.astype(np.float64)
    talk = np.clip(first + 0.7 * np.roll(first, 8000), -32768, 32767).astype(np.int16)  # no gap anywhere
    clip = add_noise_floor(Clip(talk, 16000), MIC_FLOOR_DBFS, seed=1)
    listener = Listener(recognizer)
    heard = list(listener.utterances(WavFileSource(clip)))
    assert len(heard) == 3, [(h.start_s, h.end_s) for h in heard]
    assert [round(h.start_s) for h in heard] == [0, 15, 30]
    for before, after in zip(heard, heard[1:]):
        assert after.start_s >= before.end_s - 0.05  # one after another, never the same audio twice
    for h in heard[:2]:  # cut for being too long: never taken for a command
        assert h.recognition.text is None
        assert h.end_s - h.start_s == pytest.approx(listener.max_utterance_s, abs=0.1)
