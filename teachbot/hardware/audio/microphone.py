"""Audio in: the microphone (sounddevice, 16 kHz mono) or a WAV file, cut into utterances.

Both sources give 16-bit blocks to the same ``Listener``: a voice-activity
endpointer (PocketSphinx's ``Endpointer``) finds where speech starts and ends,
the speech goes to the recognizer as it arrives, and the result is ready a few
milliseconds after the endpointer has declared the end. While the robot is
speaking, only an utterance the stop-only grammar accepts is taken: the robot
does not take its own voice for the teacher's, but "stop" still interrupts it.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Protocol

import numpy as np

from teachbot.hardware.audio.base import AudioError, AudioUnavailable, Recognition, Recognizer, Speaker, Timings
from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, SAMPLE_RATE, Clip, add_noise_floor, read_wav, resample, \
    stream_wav, wav_info


log = logging.getLogger(__name__)


class AudioSource(Protocol):
    """16 kHz mono 16-bit audio in blocks; the iteration ends when the source does."""

    sample_rate: int

    def blocks(self) -> Iterator[bytes]: ...

    def close(self) -> None: ...


class WavFileSource:
    """A WAV file (any kind ``signal.read_wav`` reads, any rate: resampled to 16 kHz) played into the listener.

    A path is read and resampled block by block (``signal.stream_wav``), so a clip of any length takes
    bounded memory; a ``Clip`` is played from memory. ``realtime`` paces the blocks as a microphone would;
    otherwise they come as fast as they are consumed (tests, benchmarks). ``trailing_silence_s`` of zeros is
    appended, as a microphone keeps delivering after the teacher stops. ``noise_floor_dbfs``: white noise at
    that level is added to every block, as a microphone's own noise (``None``: none).
    """

    sample_rate = SAMPLE_RATE

    def __init__(self, wav: str | Path | Clip, *, block_s: float = 0.03, realtime: bool = False,
                 trailing_silence_s: float = 0.0, noise_floor_dbfs: float | None = None, seed: int = 0) -> None:
        if isinstance(wav, Clip):
            self.clip: Clip | None = resample(wav, SAMPLE_RATE)
            self.path: Path | None = None
        else:
            self.clip = None
            self.path = Path(wav)
            wav_info(self.path)  # a clear error now for a missing or unreadable file
        self.block_bytes = 2 * max(1, int(round(block_s * SAMPLE_RATE)))
        self.realtime = realtime
        self.trailing_silence_s = trailing_silence_s
        self.noise_floor_dbfs = noise_floor_dbfs
        self.seed = seed
        self._closed = threading.Event()

    def _chunks(self) -> Iterator[bytes]:
        import numpy as np

        rng = np.random.default_rng(self.seed)
        sigma = None if self.noise_floor_dbfs is None else 32768.0 * 10.0 ** (self.noise_floor_dbfs / 20.0)

        def noisy(samples):
            if sigma is None:
                return np.ascontiguousarray(samples, dtype="<i2").tobytes()
            x = samples.astype(np.float64) + rng.normal(0.0, sigma, len(samples))
            return np.clip(np.round(x), -32768, 32767).astype("<i2").tobytes()

        if self.clip is not None:
            yield noisy(self.clip.samples)
        else:
            for block in stream_wav(self.path, SAMPLE_RATE):
                yield noisy(block)
        tail = int(round(self.trailing_silence_s * SAMPLE_RATE))
        if tail:
            yield noisy(np.zeros(tail, dtype=np.int16))

    def blocks(self) -> Iterator[bytes]:
        start = time.monotonic()
        sent = 0
        pending = b""
        for chunk in self._chunks():
            pending += chunk
            while len(pending) >= self.block_bytes:
                if self._closed.is_set():
                    return
                if self.realtime:
                    delay = start + sent / 2 / SAMPLE_RATE - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                block, pending = pending[:self.block_bytes], pending[self.block_bytes:]
                sent += len(block)
                yield block
        if pending and not self._closed.is_set():
            yield pending

    def close(self) -> None:
        self._closed.set()


class SoundDeviceSource:
    """The default microphone through sounddevice (PortAudio), 16 kHz mono int16."""

    sample_rate = SAMPLE_RATE

    def __init__(self, *, device: int | str | None = None, block_s: float = 0.03) -> None:
        self.device = device
        self.block_frames = max(1, int(round(block_s * SAMPLE_RATE)))
        self._queue: queue.Queue[bytes | None] = queue.Queue()
        self._stream = None
        self._closed = threading.Event()

    @staticmethod
    def check(device: int | str | None = None) -> None:
        """Raise ``AudioUnavailable`` with one sentence if no microphone can be opened."""
        sd = _sounddevice()
        try:
            sd.check_input_settings(device=device, samplerate=SAMPLE_RATE, channels=1, dtype="int16")
        except Exception as exc:  # PortAudioError, ValueError
            raise AudioUnavailable(f"no microphone is available ({_one_line(exc)}); type instead.") from None

    def open(self) -> "SoundDeviceSource":
        sd = _sounddevice()
        self.check(self.device)

        def callback(indata, frames, time_info, status) -> None:  # PortAudio thread
            self._queue.put(bytes(indata))

        try:
            self._stream = sd.RawInputStream(samplerate=SAMPLE_RATE, blocksize=self.block_frames, device=self.device,
                                             channels=1, dtype="int16", callback=callback)
            self._stream.start()
        except Exception as exc:
            raise AudioUnavailable(f"the microphone could not be opened ({_one_line(exc)}); type instead.") from None
        return self

    def blocks(self) -> Iterator[bytes]:
        if self._stream is None:
            self.open()
        while not self._closed.is_set():
            try:
                block = self._queue.get(timeout=0.1)
            except queue.Empty:
                continue
            if block is None:
                return
            yield block

    def close(self) -> None:
        self._closed.set()
        self._queue.put(None)
        if self._stream is not None:
            try:
                self._stream.stop()
                self._stream.close()
            finally:
                self._stream = None


def _sounddevice():
    try:
        import sounddevice
    except ImportError:
        raise AudioUnavailable("the microphone needs the Python package sounddevice (pip install sounddevice).") \
            from None
    except OSError:  # the PortAudio shared library is missing
        raise AudioUnavailable("the microphone needs the PortAudio library (apt-get install libportaudio2).") \
            from None
    return sounddevice


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _as_bytes(block) -> bytes:
    """A block of 16-bit samples as bytes: bytes-like objects as they are, numpy arrays as little-endian int16."""
    if isinstance(block, (bytes, bytearray, memoryview)):
        if len(block) % 2:  # half a sample: everything after it would be read out of step
            raise ValueError(f"an audio block of {len(block)} bytes does not hold whole 16-bit samples")
        return bytes(block)
    if hasattr(block, "dtype"):
        import numpy as np

        return np.ascontiguousarray(block, dtype="<i2").tobytes()
    raise TypeError(f"an audio block must be bytes of 16-bit samples, not {type(block).__name__}")


@dataclass(frozen=True)
class EndpointerConfig:
    """Voice-activity endpointing: ``window_s`` of audio decides, ``ratio`` of it must agree.

    ``vad_mode`` 0 (loose) … 3 (strict) is the aggressiveness of the detector.
    """

    window_s: float = 0.3
    ratio: float = 0.7
    """0.9 (PocketSphinx's default) missed short cues at 20 dB SNR ("stop", "next step", "first step" at 185–200 wpm:
    no speech detected in 5 of 448 bench clips); 0.7 detects them and ends an utterance sooner (end of speech ->
    intent 484 -> 419 ms on the short cues; 440 -> 377 ms median over the whole bench) but has cost "it has two
    subtasks" and "the subtask is a primitive subtask" at 20 dB SNR (en-us@185: no hypothesis, about as many clips
    as it won); 0.5 lost "go to the parent subtask" at 20 dB SNR in all four voices."""
    vad_mode: int = 0
    preroll_s: float = 0.6
    """Audio from before the detected start that the recognizer hears too: in noise the detector fires late,
    after the unvoiced onset ("st…", "wh…"), and a clipped onset turns "stop" into "no" (``teachbot bench asr``)."""


@dataclass(frozen=True)
class Heard:
    """One utterance the listener cut from the stream: where it was (stream seconds) and its recognition."""

    recognition: Recognition
    start_s: float
    end_s: float
    detected_s: float
    while_speaking: bool = False


class Listener:
    """Endpointing plus recognition over any ``AudioSource``.

    Utterances are decoded with ``main_grammar``. One that starts while
    ``speaker.is_speaking`` is delivered only if the ``stop_grammar`` (a grammar
    name loaded in the recognizer) accepts it, and then it stops the speaker;
    anything else heard while speaking is dropped (``dropped`` counts them).
    """

    def __init__(self, recognizer: Recognizer, *, speaker: Speaker | None = None, main_grammar: str = "main",
                 stop_grammar: str | None = None, endpointer: EndpointerConfig | None = None,
                 max_utterance_s: float = 15.0) -> None:
        self.recognizer = recognizer
        self.speaker = speaker
        self.main_grammar = main_grammar
        self.stop_grammar = stop_grammar
        self.endpointer = endpointer or EndpointerConfig()
        self.max_utterance_s = max_utterance_s
        self.dropped = 0
        self.errors = 0
        self.last_error: BaseException | None = None

    def _make_endpointer(self):
        try:
            from pocketsphinx import Endpointer
        except ImportError:
            raise AudioUnavailable("voice-activity detection needs the Python package pocketsphinx "
                                   "(pip install pocketsphinx).") from None
        cfg = self.endpointer
        return Endpointer(window=cfg.window_s, ratio=cfg.ratio, vad_mode=cfg.vad_mode, sample_rate=SAMPLE_RATE)

    def utterances(self, source: AudioSource) -> Iterator[Heard]:
        """Yield each utterance recognized in the source, as soon as its end is detected.

        An utterance still going after ``max_utterance_s`` is cut there and refused (no command lasts that
        long); if the talk goes on, what follows is a new utterance from the cut.

        A block that cannot be processed (not audio, or an engine error on it) loses the utterance it was
        part of, not the stream: it is counted in ``errors`` (the last in ``last_error``), the endpointer and
        the recognizer start afresh, and listening goes on with the next block.
        """
        ep = self._make_endpointer()
        frame_bytes = ep.frame_bytes
        pending = b""
        consumed = 0  # bytes handed to the endpointer
        history = bytearray()  # the last few frames before ``consumed``, for the pre-roll
        keep = 2 * int(round((self.endpointer.preroll_s + self.endpointer.window_s + 0.1) * SAMPLE_RATE))
        in_utt = False
        skipping = False
        speaking_at_start = False
        utt_start = 0.0
        cut_at: float | None = None  # where an utterance was cut for being too long while the talk went on
        for block in source.blocks():
            try:
                pending += _as_bytes(block)
            except (TypeError, ValueError) as exc:
                self._error(exc)
                continue
            while len(pending) >= frame_bytes:
                frame, pending = pending[:frame_bytes], pending[frame_bytes:]
                consumed += len(frame)
                history += frame
                if len(history) > keep:
                    del history[: len(history) - keep]
                heard = None
                try:
                    speech = ep.process(frame)
                except (RuntimeError, ValueError, IndexError, TypeError) as exc:  # the endpointer's own state is lost
                    self._error(exc)
                    in_utt = self._abandon(in_utt)
                    skipping = False
                    cut_at = None
                    ep = self._make_endpointer()
                    continue
                if skipping:  # the rest of an utterance that was lost: not a new one
                    skipping = ep.in_speech
                    continue
                if not ep.in_speech:
                    cut_at = None
                try:
                    if speech is not None:
                        if not in_utt:
                            speaking_at_start, utt_start = self._open(ep, history, consumed, cut_at)
                            in_utt, cut_at = True, None
                        self.recognizer.feed(speech)
                    if in_utt:
                        now = consumed / 2 / SAMPLE_RATE
                        too_long = now - utt_start > self.max_utterance_s
                        if not ep.in_speech or too_long:
                            in_utt = False
                            heard = self._end(now if too_long else ep.speech_end, now, utt_start, speaking_at_start,
                                              too_long=too_long)
                            cut_at = now if too_long and ep.in_speech else None
                except (AudioError, RuntimeError, ValueError, IndexError, TypeError) as exc:
                    self._error(exc)
                    in_utt = self._abandon(in_utt)
                    skipping = ep.in_speech
                    cut_at = None
                    continue
                if heard is not None:
                    yield heard
        # the stream ended
        heard = None
        try:
            if (ep.in_speech or in_utt) and not skipping:
                pending = pending[: len(pending) - len(pending) % 2]
                # the endpointer's end_stream takes a last frame of at most frame_bytes, never an empty one
                speech = ep.end_stream(pending or b"\0\0") if ep.in_speech else None
                consumed += len(pending)
                if speech is not None:
                    if not in_utt:
                        speaking_at_start, utt_start = self._open(ep, history, consumed - len(pending), cut_at)
                        in_utt = True
                    self.recognizer.feed(speech)
                if in_utt:
                    now = consumed / 2 / SAMPLE_RATE
                    in_utt = False
                    heard = self._end(now, now, utt_start, speaking_at_start,
                                      too_long=now - utt_start > self.max_utterance_s)
        except (AudioError, RuntimeError, ValueError, IndexError, TypeError) as exc:
            self._error(exc)
            self._abandon(in_utt)
        if heard is not None:
            yield heard

    def _error(self, exc: BaseException) -> None:
        self.errors += 1
        self.last_error = exc
        log.warning("an audio block could not be processed (%s); listening goes on", _one_line(exc))

    def _abandon(self, in_utt: bool) -> bool:
        """Drop the utterance in progress (the recognizer is left ready for the next one)."""
        if in_utt:
            try:
                self.recognizer.finish()
            except Exception as exc:  # the engine is in trouble already; the next start() resets it
                log.warning("the recognizer could not close an utterance (%s)", _one_line(exc))
        return False

    def _open(self, ep, history: bytearray, consumed: int, cut_at: float | None) -> tuple[bool, float]:
        """Start an utterance: whether the speaker was talking, and where it starts (stream seconds). It starts
        where the endpointer detected speech, with the pre-roll before it, or, where the talk went on after an
        utterance was cut at ``cut_at`` for being too long, at the cut (that audio was heard already)."""
        speaking = self._begin()
        if cut_at is not None:
            return speaking, cut_at
        self._feed_preroll(history, consumed, ep.speech_start)
        return speaking, ep.speech_start

    def _feed_preroll(self, history: bytearray, consumed: int, speech_start: float) -> None:
        """Feed up to ``preroll_s`` of the audio just before ``speech_start`` (stream seconds)."""
        want = int(round(self.endpointer.preroll_s * SAMPLE_RATE))
        if want <= 0:
            return
        start_byte = 2 * int(round(speech_start * SAMPLE_RATE))
        hist_start = consumed - len(history)
        lo = max(hist_start, start_byte - 2 * want)
        if start_byte > lo:
            self.recognizer.feed(bytes(history[lo - hist_start:start_byte - hist_start]))

    def _begin(self) -> bool:
        speaking = bool(self.speaker is not None and self.speaker.is_speaking)
        if self.recognizer.active_grammar != self.main_grammar:
            self.recognizer.use(self.main_grammar)
        self.recognizer.start()
        return speaking

    def _end(self, speech_end: float, now: float, start: float, speaking: bool, *,
             too_long: bool = False) -> Heard | None:
        result = self.recognizer.finish()
        if too_long and result.accepted:  # no command lasts that long: noise or talk the grammar was forced onto
            result = replace(result, text=None, rejected="too_long")
        timings = replace(result.timings, end_of_speech_s=max(0.0, now - speech_end) + result.timings.finalize_s)
        result = replace(result, timings=timings)
        if speaking:
            if self.stop_grammar is None:
                self.dropped += 1
                return None
            # decoded with the full grammar, so "stop" has to beat every other sentence, then checked
            # against the stop-only grammar: anything else heard while speaking is the robot's own voice
            if not result.accepted or not self.recognizer.accepts(result.text or "", self.stop_grammar):
                self.dropped += 1
                return None
            if self.speaker is not None:
                self.speaker.stop()
        return Heard(recognition=result, start_s=start, end_s=speech_end, detected_s=now, while_speaking=speaking)

    def listen_once(self, source: AudioSource) -> Heard | None:
        """The first utterance of the source (``None`` if it holds no speech)."""
        for heard in self.utterances(source):
            source.close()
            return heard
        return None

    def run_in_thread(self, source: AudioSource, deliver) -> threading.Thread:
        """Listen in a daemon thread, calling ``deliver(heard)`` for every utterance."""

        def loop() -> None:
            try:
                for heard in self.utterances(source):
                    deliver(heard)
            except AudioError as exc:
                deliver(exc)

        thread = threading.Thread(target=loop, name="teachbot-listener", daemon=True)
        thread.start()
        return thread


def has_digital_silence(clip: Clip) -> bool:
    """Whether the clip holds stretches of exact zeros (raw text-to-speech output; no microphone gives them)."""
    import numpy as np

    zeros = np.count_nonzero(clip.samples == 0)
    return zeros > 0.05 * max(1, len(clip.samples))


def speech_region(clip: Clip, endpointer: EndpointerConfig | None = None) -> tuple[float, float] | None:
    """(start, end) in seconds from the first detected speech to the last, or ``None`` if there is none."""
    listener = Listener(_NullRecognizer(), endpointer=endpointer)
    first = last = None
    for heard in listener.utterances(WavFileSource(clip, trailing_silence_s=0.5)):
        first = heard.start_s if first is None else first
        last = heard.end_s
    return None if first is None else (first, last)


LONG_CLIP_S = 30.0
"""A file longer than this is streamed through the listener (``_recognize_long``) rather than read whole."""


def recognize_file(recognizer: Recognizer, wav: str | Path | Clip, *, endpointer: EndpointerConfig | None = None,
                   grammar: str = "main", margin_s: float = 0.3, max_utterance_s: float = 15.0) -> Recognition:
    """Recognize a whole clip as one utterance (``teachbot listen``, ``@audio``).

    Raw TTS clips get a microphone-like noise floor (``MIC_FLOOR_DBFS``; their digital silence throws the
    recognizer off); the endpointer finds where the speech is, and everything
    from its first start to its last end (with ``margin_s`` either side) is
    decoded as one utterance, so a pause inside a sentence does not split it.
    The recognizer is primed with the clip first (``prime``), so a fresh
    recognizer's cepstral mean does not cost the clip.
    """

    import numpy as np

    from teachbot.hardware.audio.signal import pad

    if not isinstance(wav, Clip):
        if wav_info(wav).seconds > LONG_CLIP_S:
            return _recognize_long(recognizer, Path(wav), grammar=grammar, endpointer=endpointer,
                                   max_utterance_s=max_utterance_s)
        wav = read_wav(wav)
    clip = resample(wav, SAMPLE_RATE)
    if len(clip.samples) == 0:
        return Recognition(text=None, rejected="no_speech", grammar=grammar, timings=Timings())
    # quiet room noise before and after, as a microphone hears around a sentence
    silent = has_digital_silence(clip)
    lead = Clip(np.zeros(int(0.5 * SAMPLE_RATE), dtype=np.int16), SAMPLE_RATE)
    tail = Clip(np.zeros(int(0.8 * SAMPLE_RATE), dtype=np.int16), SAMPLE_RATE)
    clip = Clip(np.concatenate([lead.samples, clip.samples, tail.samples]), SAMPLE_RATE)
    level = MIC_FLOOR_DBFS if silent else max(MIC_FLOOR_DBFS, _noise_level_dbfs(clip.samples[len(lead.samples):
                                                                   len(clip.samples) - len(tail.samples)]))
    quiet = add_noise_floor(Clip(np.zeros(len(clip.samples), dtype=np.int16), SAMPLE_RATE), level, seed=0)
    if silent:
        clip = add_noise_floor(clip, MIC_FLOOR_DBFS, seed=0)
    else:
        body = slice(len(lead.samples), len(clip.samples) - len(tail.samples))
        samples = quiet.samples.copy()
        samples[body] = clip.samples[body]
        clip = Clip(samples, SAMPLE_RATE)
    if recognizer.active_grammar != grammar:
        recognizer.use(grammar)
    if hasattr(recognizer, "prime"):
        recognizer.prime(clip.to_bytes())
    heard = list(Listener(recognizer, main_grammar=grammar, endpointer=endpointer,
                          max_utterance_s=max_utterance_s).utterances(WavFileSource(clip)))
    if not heard:
        return Recognition(text=None, rejected="no_speech", grammar=grammar, timings=Timings())
    if len(heard) == 1:
        return heard[0].recognition
    region = (heard[0].start_s, heard[-1].end_s)
    if region[1] - region[0] > max_utterance_s:  # several utterances, not one sentence with pauses
        return _first_accepted(heard)
    # several pieces: decode everything from the first start to the last end as one utterance
    start = max(0, int((region[0] - margin_s) * SAMPLE_RATE))
    end = min(len(clip.samples), int((region[1] + margin_s) * SAMPLE_RATE))
    # a clip that starts or ends with speech gets quiet room noise around it, as a microphone would hear
    head = max(0.0, margin_s - region[0])
    tail = max(0.0, region[1] + margin_s - clip.seconds)
    segment = Clip(clip.samples[start:end], SAMPLE_RATE)
    if head > 0 or tail > 0:
        padded = pad(segment, head, tail)
        noise = add_noise_floor(Clip(np.zeros(len(padded.samples), dtype=np.int16), SAMPLE_RATE), MIC_FLOOR_DBFS,
                                seed=3)
        mask = np.ones(len(padded.samples), dtype=bool)
        mask[int(round(head * SAMPLE_RATE)):int(round(head * SAMPLE_RATE)) + len(segment.samples)] = False
        samples = padded.samples.copy()
        samples[mask] = noise.samples[mask]
        segment = Clip(samples, SAMPLE_RATE)
    if recognizer.active_grammar != grammar:
        recognizer.use(grammar)
    data = segment.to_bytes()
    recognizer.start()
    for block in range(0, len(data), 960):  # as the microphone delivers it, 30 ms at a time
        recognizer.feed(data[block:block + 960])
    return recognizer.finish()


def _first_accepted(heard: list[Heard]) -> Recognition:
    for h in heard:
        if h.recognition.accepted:
            return h.recognition
    return heard[-1].recognition


def _recognize_long(recognizer: Recognizer, path: Path, *, grammar: str, endpointer: EndpointerConfig | None,
                    max_utterance_s: float) -> Recognition:
    """A long file streamed through the listener: the first accepted utterance (memory bounded)."""
    import numpy as np

    if recognizer.active_grammar != grammar:
        recognizer.use(grammar)
    if hasattr(recognizer, "prime"):  # the first seconds, to set the cepstral mean as the short path does
        head = []
        got = 0
        for block in stream_wav(path, SAMPLE_RATE):
            head.append(block)
            got += len(block)
            if got >= 10 * SAMPLE_RATE:
                break
        if head:
            primer = add_noise_floor(Clip(np.concatenate(head), SAMPLE_RATE), MIC_FLOOR_DBFS, seed=1)
            recognizer.prime(primer.to_bytes())
    listener = Listener(recognizer, main_grammar=grammar, endpointer=endpointer, max_utterance_s=max_utterance_s)
    last = None
    for h in listener.utterances(WavFileSource(path, noise_floor_dbfs=MIC_FLOOR_DBFS, trailing_silence_s=0.8)):
        if h.recognition.accepted:
            return h.recognition
        last = h.recognition
    return last or Recognition(text=None, rejected="no_speech", grammar=grammar, timings=Timings())


def _noise_level_dbfs(samples) -> float:
    """The clip's own background level: RMS of its quietest 20 ms frames (10th percentile), in dBFS."""
    import numpy as np

    x = samples.astype(np.float64)
    frame = SAMPLE_RATE // 50
    n = len(x) // frame
    if n == 0:
        return -60.0
    rms = np.sqrt((x[: n * frame].reshape(n, frame) ** 2).mean(axis=1))
    quiet = float(np.percentile(rms, 10))
    return 20.0 * np.log10(max(quiet, 1.0) / 32768.0)


class _NullRecognizer:
    """Accepts audio and recognizes nothing: lets the listener find speech regions only."""

    sample_rate = SAMPLE_RATE
    active_grammar = "main"

    def use(self, name: str) -> None:
        pass

    def start(self) -> None:
        pass

    def feed(self, data: bytes) -> None:
        pass

    def finish(self) -> Recognition:
        return Recognition(text=None, rejected="no_hypothesis")


class UtteranceRecorder(_NullRecognizer):
    """Recognizes nothing and keeps the audio it is fed: one utterance, endpointed (with its pre-roll) exactly as
    speech to the robot is (``speech.enrollment.record_sentences``)."""

    def __init__(self) -> None:
        self._parts: list[bytes] = []
        self.last: np.ndarray | None = None
        """(n,) int16 at 16 kHz: the last utterance heard."""

    def start(self) -> None:
        self._parts = []

    def feed(self, data: bytes) -> None:
        self._parts.append(bytes(data))

    def finish(self) -> Recognition:
        self.last = np.frombuffer(b"".join(self._parts), dtype="<i2").astype(np.int16)
        return super().finish()
