"""Audio clips as numbers: WAV reading and writing, resampling to 16 kHz, noise.

Everything here works on mono 16-bit samples held in numpy arrays; rates are in
hertz and durations in seconds. A clip made by a text-to-speech engine contains
exact digital silence, which no microphone produces and which throws the
recognizer's noise estimate off, so test and benchmark clips get a noise floor.
"""

from __future__ import annotations

import wave
from dataclasses import dataclass
from math import gcd
from pathlib import Path

import numpy as np

SAMPLE_RATE = 16000
"""The rate the recognizers and the microphone work at (Hz)."""


@dataclass(frozen=True)
class Clip:
    """Mono 16-bit audio: ``samples`` (int16) at ``rate`` Hz."""

    samples: np.ndarray
    rate: int

    @property
    def seconds(self) -> float:
        return len(self.samples) / float(self.rate)

    def to_bytes(self) -> bytes:
        return np.ascontiguousarray(self.samples, dtype="<i2").tobytes()


@dataclass(frozen=True)
class WavInfo:
    """What a sound file's header says: ``rate`` (Hz), ``channels``, ``frames`` per channel, ``subtype``."""

    rate: int
    channels: int
    frames: int
    subtype: str = ""

    @property
    def seconds(self) -> float:
        return self.frames / float(self.rate) if self.rate else 0.0


def _audio_error(message: str):
    from teachbot.hardware.audio.base import AudioError

    return AudioError(message)


def _soundfile():
    try:
        import soundfile
    except (ImportError, OSError):  # the package, or the libsndfile it bundles, is missing
        return None
    return soundfile


def wav_info(path: str | Path) -> WavInfo:
    """The header of a sound file (any WAV kind libsndfile reads: 8/16/24/32-bit, float, any rate and channels)."""
    path = Path(path)
    if not path.is_file():
        raise _audio_error(f"cannot find the sound file {path}.")
    sf = _soundfile()
    if sf is not None:
        try:
            info = sf.info(str(path))
        except Exception as exc:  # soundfile.LibsndfileError (a RuntimeError), or a bad header
            raise _audio_error(f"{path} is not a sound file teachbot can read ({_one_line(exc)}).") from None
        return WavInfo(int(info.samplerate), int(info.channels), int(info.frames), str(info.subtype))
    try:
        with wave.open(str(path), "rb") as w:
            return WavInfo(w.getframerate(), w.getnchannels(), w.getnframes(), f"PCM_{8 * w.getsampwidth()}")
    except (wave.Error, EOFError) as exc:
        raise _audio_error(f"{path} is not a PCM WAV file ({_one_line(exc)}).") from None


def read_wav(path: str | Path) -> Clip:
    """A whole sound file as one mono clip at its own rate (channels are averaged).

    Any WAV libsndfile reads (through the ``soundfile`` package): 8/16/24/32-bit integer or float samples,
    any rate, any channel count; without it, the standard library's PCM reader (8/16/24/32-bit).
    A long file takes memory in proportion: ``stream_wav`` reads one in blocks instead.
    """
    path = Path(path)
    info = wav_info(path)
    if info.frames == 0:
        return Clip(np.zeros(0, dtype=np.int16), info.rate or SAMPLE_RATE)
    blocks = list(_mono_blocks(path, info, block_frames=1 << 16))
    data = np.concatenate(blocks) if blocks else np.zeros(0, dtype=np.float32)
    return Clip(_to_int16(data.astype(np.float64) * 32768.0), info.rate)


def stream_wav(path: str | Path, rate: int = SAMPLE_RATE, *, block_s: float = 0.5):
    """A sound file as mono int16 blocks at ``rate`` Hz, read and resampled piece by piece (memory bounded).

    Yields numpy int16 arrays of about ``block_s`` seconds (the last may be shorter). The resampler keeps its
    state from block to block (``soxr.ResampleStream``), so the result is one continuous signal.
    """
    path = Path(path)
    info = wav_info(path)
    if info.frames == 0 or info.rate <= 0:
        return
    block_frames = max(1, int(round(block_s * info.rate)))
    stream = None
    if info.rate != rate:
        stream = _resample_stream(info.rate, rate)
    for block in _mono_blocks(path, info, block_frames):
        if stream is not None:
            block = stream(block, False)
        if len(block):
            yield _to_int16(block.astype(np.float64) * 32768.0)
    if stream is not None:
        tail = stream(np.zeros(0, dtype=np.float32), True)
        if len(tail):
            yield _to_int16(tail.astype(np.float64) * 32768.0)


def _resample_stream(rate_in: int, rate_out: int):
    """``f(block, last) -> block``: a stateful resampler (soxr when installed, else polyphase per block)."""
    try:
        import soxr
    except ImportError:
        soxr = None
    if soxr is not None:
        rs = soxr.ResampleStream(rate_in, rate_out, 1, dtype="float32", quality="HQ")
        return lambda block, last: rs.resample_chunk(np.ascontiguousarray(block, dtype=np.float32), last=last)
    from scipy.signal import resample_poly

    g = gcd(rate_in, rate_out)
    return lambda block, last: (resample_poly(block.astype(np.float64), rate_out // g, rate_in // g)
                                if len(block) else np.zeros(0, dtype=np.float64))


def _mono_blocks(path: Path, info: WavInfo, block_frames: int):
    """Mono float blocks in [-1, 1) of ``block_frames`` frames (channels averaged)."""
    sf = _soundfile()
    try:
        if sf is not None:
            for block in sf.blocks(str(path), blocksize=block_frames, dtype="float32", always_2d=True):
                yield block.mean(axis=1) if block.shape[1] > 1 else block[:, 0]
            return
        with wave.open(str(path), "rb") as w:
            width, channels = w.getsampwidth(), w.getnchannels()
            while True:
                raw = w.readframes(block_frames)
                if not raw:
                    return
                data = _pcm_to_float(raw, width, path)
                if channels > 1:
                    data = data[: len(data) - len(data) % channels].reshape(-1, channels).mean(axis=1)
                yield data.astype(np.float32)
    except (wave.Error, EOFError) as exc:
        raise _audio_error(f"{path} could not be read to the end ({_one_line(exc)}).") from None
    except RuntimeError as exc:  # soundfile.LibsndfileError
        raise _audio_error(f"{path} could not be read to the end ({_one_line(exc)}).") from None


def _pcm_to_float(raw: bytes, width: int, path: Path) -> np.ndarray:
    raw = raw[: len(raw) - len(raw) % width]
    if width == 1:
        return (np.frombuffer(raw, dtype=np.uint8).astype(np.float64) - 128.0) / 128.0
    if width == 2:
        return np.frombuffer(raw, dtype="<i2").astype(np.float64) / 32768.0
    if width == 3:
        b = np.frombuffer(raw, dtype=np.uint8).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        v = np.where(v >= 1 << 23, v - (1 << 24), v)
        return v.astype(np.float64) / float(1 << 23)
    if width == 4:
        return np.frombuffer(raw, dtype="<i4").astype(np.float64) / float(1 << 31)
    raise _audio_error(f"{path}: {8 * width}-bit WAV samples are not supported (use 16-bit PCM).")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def write_wav(path: str | Path, clip: Clip) -> Path:
    path = Path(path)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(clip.rate)
        w.writeframes(clip.to_bytes())
    return path


def resample(clip: Clip, rate: int = SAMPLE_RATE) -> Clip:
    """The clip at ``rate`` Hz (polyphase filtering; exact for rational ratios)."""
    if clip.rate == rate:
        return clip
    from scipy.signal import resample_poly

    g = gcd(clip.rate, rate)
    out = resample_poly(clip.samples.astype(np.float64), rate // g, clip.rate // g)
    return Clip(_to_int16(out), rate)


def pad(clip: Clip, before_s: float = 0.5, after_s: float = 0.5) -> Clip:
    """Silence before and after, as a microphone hears before and after a sentence."""
    head = np.zeros(int(round(before_s * clip.rate)), dtype=np.int16)
    tail = np.zeros(int(round(after_s * clip.rate)), dtype=np.int16)
    return Clip(np.concatenate([head, clip.samples.astype(np.int16), tail]), clip.rate)


def rms(samples: np.ndarray) -> float:
    x = samples.astype(np.float64)
    return float(np.sqrt(np.mean(x * x))) if len(x) else 0.0


MIC_FLOOR_DBFS = -50.0
"""The noise floor given to clean clips, as a quiet room through a microphone gives. Measured
(``teachbot bench asr`` clips, no threshold change): at -60 dBFS the white noise between espeak-ng's words is far
quieter than anything the acoustic model was trained on, and correct sentences score low (en-gb-x-rp@200: 0.59
intent at -0.0038, en-us@150: 0.95 / 0.87 rejection); at -50 dBFS 0.77 and 0.98 / 0.93; -45 dBFS no better."""


def add_noise_floor(clip: Clip, level_dbfs: float = MIC_FLOOR_DBFS, *, seed: int = 0) -> Clip:
    """Add white noise at ``level_dbfs`` (RMS relative to full scale), like a quiet microphone."""
    rng = np.random.default_rng(seed)
    sigma = 32768.0 * 10.0 ** (level_dbfs / 20.0)
    noisy = clip.samples.astype(np.float64) + rng.normal(0.0, sigma, len(clip.samples))
    return Clip(_to_int16(noisy), clip.rate)


def add_noise_snr(clip: Clip, snr_db: float, *, seed: int = 0, coloured: bool = True) -> Clip:
    """Add noise so that speech power / noise power is ``snr_db``.

    The speech power is measured over the loud part of the clip (frames within
    30 dB of the loudest), so leading and trailing silence do not flatter the
    ratio. ``coloured`` noise falls off with frequency (pink-like), as room and
    fan noise do; otherwise it is white.
    """
    rng = np.random.default_rng(seed)
    x = clip.samples.astype(np.float64)
    frame = max(1, int(0.02 * clip.rate))
    n = len(x) // frame
    if n == 0:
        return clip
    energies = (x[: n * frame].reshape(n, frame) ** 2).mean(axis=1)
    loud = energies[energies >= energies.max() * 1e-3]
    speech_power = float(loud.mean()) if len(loud) else 0.0
    if speech_power <= 0.0:
        return clip
    noise = rng.normal(0.0, 1.0, len(x))
    if coloured:
        spectrum = np.fft.rfft(noise)
        freqs = np.fft.rfftfreq(len(noise), 1.0 / clip.rate)
        spectrum /= np.sqrt(np.maximum(freqs, 50.0) / 50.0)
        noise = np.fft.irfft(spectrum, len(noise))
    noise *= np.sqrt(speech_power / 10.0 ** (snr_db / 10.0) / np.mean(noise * noise))
    return Clip(_to_int16(x + noise), clip.rate)


class LevelMeter:
    """The energy of every 10 ms frame of an utterance as it streams in, and from them a signal-to-noise ratio.

    ``snr_db``: the mean power of the loudest 30 % of frames (speech) over that of the quietest 15 % (the pauses
    and the pre-roll before the speech: the background), in dB. An index of how noisy the utterance is, not a
    measurement of the speech's own SNR; the rejection thresholds that depend on it are calibrated against it.
    Bounded memory: the last ``max_frames`` frames.
    """

    def __init__(self, rate: int = SAMPLE_RATE, max_frames: int = 6000) -> None:
        from collections import deque

        self.frame = rate // 100
        self._energies: deque[float] = deque(maxlen=max_frames)
        self._rest = np.zeros(0)

    def reset(self) -> None:
        self._energies.clear()
        self._rest = np.zeros(0)

    def feed(self, data: bytes) -> None:
        x = np.concatenate([self._rest, np.frombuffer(data, dtype="<i2").astype(np.float64)])
        n = len(x) // self.frame
        if n:
            self._energies.extend((x[: n * self.frame].reshape(n, self.frame) ** 2).mean(axis=1).tolist())
        self._rest = x[n * self.frame:]

    def energies(self) -> np.ndarray:
        """The mean power of each 10 ms frame held (oldest first), shape (n_frames,)."""
        return np.asarray(self._energies, dtype=np.float64)

    def speech_power(self) -> float:
        """The mean power of the loudest 30 % of the frames held: the utterance's speech level (0 with none)."""
        e = np.sort(self.energies())
        return float(e[int(0.7 * len(e)):].mean()) if len(e) else 0.0

    def snr_db(self) -> float | None:
        if len(self._energies) < 20:
            return None
        e = np.sort(self.energies())
        noise = float(e[: max(1, int(0.15 * len(e)))].mean())
        return 10.0 * float(np.log10(max(self.speech_power(), 1e-9) / max(noise, 1e-9)))


def frames(data: bytes, frame_bytes: int):
    """Split raw 16-bit audio into blocks of ``frame_bytes`` (the last may be shorter)."""
    for start in range(0, len(data), frame_bytes):
        yield data[start:start + frame_bytes]


def _to_int16(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)
