"""Streaming noise suppression in front of a recognizer: a short-time Wiener filter.

The acoustic model was trained on quiet speech; steady room or fan noise at 10 dB SNR fills every feature frame
with energy it never saw. ``NoiseSuppressor`` estimates the noise spectrum from the first ``noise_s`` of each
utterance (the listener's pre-roll: audio from before the speech began) and then from the frames where nothing
louder than it is heard, and scales every short-time spectrum by the decision-directed Wiener gain
(a-priori SNR smoothed over frames, as in Ephraim and Malah's estimator), never under ``gain_floor``. Where the
noise is under ``min_level_dbfs`` (a quiet microphone) the audio passes unchanged.

Frames of ``frame`` samples, hop ``frame // 2``, square-root Hann windows for analysis and synthesis (their
product sums to one at half overlap, so a gain of one gives back the input). Audio is 16-bit mono bytes in and
out; the output lags the input by the estimation stretch, and ``flush`` gives back the rest at the end of an
utterance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DenoiseConfig:
    sample_rate: int = 16000
    frame: int = 512
    noise_s: float = 0.25
    """How much of the utterance's start estimates the noise (within the listener's 0.6 s pre-roll)."""
    min_level_dbfs: float = -42.0
    """Noise under this level (RMS, dB full scale) is left alone: the -50 dBFS floor of a quiet microphone is
    what the recogniser's thresholds were calibrated with."""
    gain_floor: float = 0.15
    smoothing: float = 0.98
    """Weight of the last frame's clean-speech estimate in the a-priori SNR (decision-directed)."""
    noise_update: float = 0.95
    """Per-frame memory of the noise spectrum where a frame is no louder than twice the estimate."""


class NoiseSuppressor:
    """One utterance at a time: ``reset``, ``process`` (bytes in, bytes out, possibly none yet), ``flush``."""

    def __init__(self, config: DenoiseConfig | None = None) -> None:
        self.config = config or DenoiseConfig()
        n = self.config.frame
        self._hop = n // 2
        self._window = np.sqrt(np.hanning(n + 1)[:n])  # periodic
        self._estimate_frames = max(1, int(round(self.config.noise_s * self.config.sample_rate / self._hop)))
        self.reset()

    def reset(self) -> None:
        self._held: list[np.ndarray] = []  # input held back until the noise is estimated
        self._noise: np.ndarray | None = None
        self._active: bool | None = None  # decided once per utterance
        self._inbuf = np.zeros(0)
        self._overlap = np.zeros(self._hop)
        self._prev_clean: np.ndarray | None = None
        self.noise_dbfs: float | None = None

    def process(self, data: bytes) -> bytes:
        x = np.frombuffer(data, dtype="<i2").astype(np.float64)
        if self._active is None:
            self._held.append(x)
            held = np.concatenate(self._held)
            if len(held) < (self._estimate_frames + 1) * self._hop:
                return b""
            self._decide(held)
            self._held = []
            x = held
        if not self._active:
            return _to_bytes(x)
        return _to_bytes(self._run(x))

    def flush(self) -> bytes:
        """The rest of the utterance (the input held back, and the last half frame)."""
        if self._active is None:
            held = np.concatenate(self._held) if self._held else np.zeros(0)
            self._held = []
            if len(held) < 2 * self._hop:
                self._active = False
                return _to_bytes(held)
            self._decide(held)
            if not self._active:
                return _to_bytes(held)
            out = self._run(held)
        elif not self._active:
            return b""
        else:
            out = np.zeros(0)
        pending = len(self._inbuf)
        tail = self._run(np.zeros(self._hop * 2))  # pushes the buffered samples through
        return _to_bytes(np.concatenate([out, tail[: pending + self._hop]])[: len(out) + pending])

    # ------------------------------------------------------------------------------------------
    def _spectra(self, x: np.ndarray) -> np.ndarray:
        n, hop = self.config.frame, self._hop
        count = max(0, (len(x) - n) // hop + 1)
        if count == 0:
            return np.zeros((0, n // 2 + 1))
        idx = np.arange(n)[None, :] + hop * np.arange(count)[:, None]
        return np.abs(np.fft.rfft(x[idx] * self._window, axis=1)) ** 2

    def _decide(self, head: np.ndarray) -> None:
        power = self._spectra(head[: (self._estimate_frames + 1) * self._hop])
        noise = power.mean(axis=0) if len(power) else np.zeros(self.config.frame // 2 + 1)
        # Parseval over the half spectrum: power per sample of the unwindowed signal
        level = float(2.0 * np.sum(noise) / (self.config.frame * np.sum(self._window ** 2)))
        self.noise_dbfs = 10.0 * np.log10(max(level, 1e-12) / 32768.0 ** 2)
        self._noise = np.maximum(noise, 1e-6)
        self._active = self.noise_dbfs >= self.config.min_level_dbfs

    def _run(self, x: np.ndarray) -> np.ndarray:
        """Overlap-add over the buffered input plus ``x``; returns the samples now complete."""
        cfg = self.config
        n, hop = cfg.frame, self._hop
        buf = np.concatenate([self._inbuf, x])
        out = []
        start = 0
        while start + n <= len(buf):
            frame = buf[start:start + n] * self._window
            spec = np.fft.rfft(frame)
            power = np.abs(spec) ** 2
            gamma = power / self._noise
            if self._prev_clean is None:
                xi = np.maximum(gamma - 1.0, 0.0)
            else:
                xi = cfg.smoothing * self._prev_clean / self._noise + (1 - cfg.smoothing) * np.maximum(gamma - 1.0, 0.0)
            gain = np.maximum(xi / (1.0 + xi), cfg.gain_floor)
            self._prev_clean = (gain ** 2) * power
            if power.sum() <= 2.0 * self._noise.sum():  # nothing louder than the noise: follow it
                self._noise = cfg.noise_update * self._noise + (1 - cfg.noise_update) * np.maximum(power, 1e-6)
            y = np.fft.irfft(spec * gain, n) * self._window
            y[:hop] += self._overlap
            out.append(y[:hop])
            self._overlap = y[hop:].copy()
            start += hop
        self._inbuf = buf[start:]
        return np.concatenate(out) if out else np.zeros(0)


def _to_bytes(x: np.ndarray) -> bytes:
    return np.clip(np.round(x), -32768, 32767).astype("<i2").tobytes()
