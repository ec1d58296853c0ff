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


def read_wav(path: str | Path) -> Clip:
    """Read a PCM WAV file (8/16/32-bit, any channel count; channels are averaged)."""
    path = Path(path)
    try:
        with wave.open(str(path), "rb") as w:
            rate, channels, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
            raw = w.readframes(w.getnframes())
    except wave.Error as exc:
        from teachbot.hardware.audio.base import AudioError

        raise AudioError(f"{path} is not a PCM WAV file ({exc}).") from None
    except EOFError:
        from teachbot.hardware.audio.base import AudioError

        raise AudioError(f"{path} is an empty or truncated WAV file.") from None
    if width == 1:
        data = (np.frombuffer(raw, dtype=np.uint8).astype(np.float64) - 128.0) * 256.0
    elif width == 2:
        data = np.frombuffer(raw, dtype="<i2").astype(np.float64)
    elif width == 4:
        data = np.frombuffer(raw, dtype="<i4").astype(np.float64) / 65536.0
    else:
        from teachbot.hardware.audio.base import AudioError

        raise AudioError(f"{path}: {8 * width}-bit WAV samples are not supported (use 16-bit PCM).")
    if channels > 1:
        data = data[: len(data) - len(data) % channels].reshape(-1, channels).mean(axis=1)
    return Clip(_to_int16(data), rate)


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


def frames(data: bytes, frame_bytes: int):
    """Split raw 16-bit audio into blocks of ``frame_bytes`` (the last may be shorter)."""
    for start in range(0, len(data), frame_bytes):
        yield data[start:start + frame_bytes]


def _to_int16(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)
