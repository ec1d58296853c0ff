"""PocketSphinx's acoustic model compensated for the room's steady noise: parallel model combination (PMC).

The model was trained on speech with little noise. In a noisy room every frame the decoder sees is the speech
*plus* the noise, and the noise fills the spectral valleys the model expects to be empty. PMC (Gales & Young
1996) moves each Gaussian mean to where the speech it models lands once the noise is added: in the log mel
filterbank domain the powers add,

    l_y = ln(exp(l_x) + exp(l_n))                      (l_x: the mean's log mel spectrum, l_n: the noise's)

and the cepstral mean is c_y = W·D·l_y (D the model's DCT, W its lifter; the inverse uses Dᵀ, since the 13
cepstra keep only the smooth part of the 25 log filter energies). Only the static cepstra are moved: scaling
the deltas by the same log-add's slope made the calibration voices worse (see ``MEASURED``).

The model's means are cepstral-mean normalized: a mean is first made absolute with a typical speech mean
(``CMN_INIT``), compensated, then normalized again by the shift the noise gives the average Gaussian, which is
what PocketSphinx's running cepstral mean does to the noisy frames.

The noise comes from the quiet frames before the speech (the listener's pre-roll), through PocketSphinx's own
front end (``speaker_adaptation.FrontEnd``), so it is the background as the decoder itself sees it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from teachbot.hardware.audio.speaker_adaptation import AcousticModel, FrontEnd, s3_parts

MEASURED = """
Issue 15, 2026-12-24, load 2-3 on 2 cores. ``PocketSphinxConfig.noise_compensation`` stays off by default. The
calibration material, on which every default is chosen, shows no gain overall.

Calibration voices: espeak-ng en-us@150 and en-gb@165; per condition 57 in-grammar and 30 out-of-grammar
sentences of ``evaluation.CORPUS``; one recognizer hears floor, 20 dB and 10 dB in turn, as
``asr_calibration --quick --noises floor,snr20,snr10 [--noise-compensation]`` does. The figures are intent
accuracy without a threshold / at the condition's own threshold rejecting 95 %:

                        floor          20 dB          10 dB
   the model as it is   0.912 / 0.895  0.868 / 0.860  0.737 / 0.526
   compensated          0.904 / 0.895  0.886 / 0.886  0.684 / 0.421
   10 dB alone, other noise draws: 0.728 / 0.579 as it is, 0.763 / 0.614 compensated
   thresholds by SNR, compensated: (13.4, -0.0016), (23.8, -0.0033), (33.3, -0.0033)

So at 10 dB it goes either way with the noise drawn (the noise swells from clip to clip).

Held out: ``bench asr``'s held-out clips, a recognizer per voice and noise condition (``asr_enroll.by_session``),
no enrollment, the thresholds without compensation. Read once; nothing was chosen on them.

   intent without threshold / as judged; out-of-grammar clips accepted
                         the model as it is      compensated
   floor (108, 14 oog)   0.880 / 0.843; 0 of 14  0.889 / 0.870; 0 of 14
   20 dB (108, 12 oog)   0.870 / 0.778; 1 of 12  0.898 / 0.833; 1 of 12
   10 dB (106, 14 oog)   0.509 / 0.142; 0 of 14  0.660 / 0.208; 0 of 14
   all three, as judged  0.590                   0.640

The held-out voices gain in every condition, but that cannot choose a default: on the calibration voices the
two ways come out even (mean intent at 95 % rejection over floor, 20 dB and both 10 dB draws: 0.769 as it is,
0.766 compensated).

Measured on the way and dropped:
- the deltas scaled by the log-add's slope as well: en-us@150 at 10 dB, intent of the hypotheses 0.842 ->
  0.807, against 0.860 for the statics alone;
- one model per session from its first clips' noise, instead of each utterance's pre-roll: held-out 10 dB
  0.651 without threshold, no better than per utterance.

What it costs: a model for a new noise level takes about 1 s to build with every stage grammar, while the
utterance goes on (the decoding then catches up); each model kept adds about 90 MB; at most
``PocketSphinxRecognizer.MAX_DECODERS`` are kept.
"""

NOISE_SECONDS = 0.5
"""How much of an utterance's start (the pre-roll before the detected speech) the noise is estimated from."""
QUIET_SHARE = 0.5
"""The share of those frames, the quietest by their energy (c0), that are taken for the noise: in noise the
endpointer fires late, and the pre-roll's end may hold the first syllable."""
LEVEL_STEP = 3.0
"""Noise estimates whose c0 (the log energy term; 1 dB on every filter is 1.15) fall in the same step of this
size share one compensated model."""


@dataclass(frozen=True)
class NoiseEstimate:
    """The background's mean cepstrum (13,), absolute (not mean-normalized), as the front end gives it."""

    cepstrum: np.ndarray

    @property
    def level(self) -> int:
        """Which ``LEVEL_STEP`` of c0 the noise is in: estimates with the same level share a model."""
        return int(np.floor(float(self.cepstrum[0]) / LEVEL_STEP))


def cepstral_basis(feat_params: dict[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """(to_log (nfilt, 13), to_cep (13, nfilt)): the lifted DCT of PocketSphinx's ``-transform dct`` front end
    (orthonormal DCT-II, lifter 1 + L/2·sin(πk/L) for k ≥ 1) and its inverse through the kept cepstra."""
    nfilt = int(feat_params.get("nfilt", 25))
    lifter = float(feat_params.get("lifter", 22))
    if feat_params.get("transform", "dct") != "dct":
        raise ValueError("noise compensation is built for the DCT front end ('-transform dct').")
    ncep = 13
    m = np.arange(nfilt) + 0.5
    D = np.array([np.cos(np.pi * k * m / nfilt) * (np.sqrt(1 / nfilt) if k == 0 else np.sqrt(2 / nfilt))
                  for k in range(ncep)])
    w = np.ones(ncep)
    if lifter > 0:
        w[1:] = 1 + lifter / 2 * np.sin(np.pi * np.arange(1, ncep) / lifter)
    return D.T / w, w[:, None] * D


def compensated_means(means: np.ndarray, noise: np.ndarray, speech_mean: np.ndarray,
                      feat_params: dict[str, str]) -> np.ndarray:
    """``means`` (codebooks, 3, densities, 13) of a 1s_c_d_dd model with the static stream moved by PMC for the
    absolute noise cepstrum ``noise`` (13,); ``speech_mean`` (13,) makes the normalized means absolute. The
    delta streams are returned as they were."""
    to_log, to_cep = cepstral_basis(feat_params)
    static = means[:, 0] + speech_mean                        # (codebooks, densities, 13), absolute
    noisy = np.logaddexp(static @ to_log.T, to_log @ noise) @ to_cep.T
    shift = (noisy - static).reshape(-1, static.shape[-1]).mean(axis=0)
    out = means.copy()
    out[:, 0] = noisy - (speech_mean + shift)                 # normalized by the noisy speech's mean
    return out


def write_means(model: AcousticModel, means: np.ndarray, folder: Path) -> Path:
    """A copy of ``model`` in ``folder`` whose ``means`` file holds ``means`` (the other files are linked);
    the SphinxTrain header, byte order mark and checksum as PocketSphinx reads them."""
    folder.mkdir(parents=True, exist_ok=True)
    for entry in model.path.iterdir():
        target = folder / entry.name
        if entry.name != "means" and not target.exists():
            target.symlink_to(entry.resolve())
    header, body = s3_parts(model.path / "means")
    n_feat = struct.unpack("<I", body[4:8])[0]
    counts = body[:12 + 4 * n_feat + 4]                      # codebooks, streams, densities, lengths, total
    payload = counts + np.ascontiguousarray(means, dtype="<f4").tobytes()
    checksum = 0
    for word in np.frombuffer(payload, dtype="<u4").tolist():
        checksum = (((checksum << 20) | (checksum >> 12)) + word) & 0xFFFFFFFF
    has_checksum = b"chksum0 yes" in header
    (folder / "means").write_bytes(header + payload + (struct.pack("<I", checksum) if has_checksum else b""))
    return folder


class NoiseCompensator:
    """Estimates an utterance's background noise and gives the folder of a model compensated for it (one per
    ``NoiseEstimate.level``, written once under ``folder``)."""

    def __init__(self, folder: Path, speech_mean: np.ndarray, model_path: str | Path | None = None) -> None:
        self.folder = Path(folder)
        self.model = AcousticModel.load(model_path)
        self.front_end = FrontEnd(self.model)
        self.speech_mean = np.asarray(speech_mean, dtype=np.float64)
        self._written: dict[int, Path] = {}

    def estimate(self, samples: np.ndarray) -> NoiseEstimate | None:
        """The noise of ``samples`` (n,) int16 at 16 kHz: the mean cepstrum of their quietest frames; ``None``
        for fewer than ten frames."""
        cep = self.front_end.cepstra(samples)
        if len(cep) < 10:
            return None
        quiet = np.sort(cep[:, 0])[max(1, int(QUIET_SHARE * len(cep))) - 1]
        return NoiseEstimate(cep[cep[:, 0] <= quiet].astype(np.float64).mean(axis=0))

    def model_for(self, noise: NoiseEstimate) -> Path:
        """The compensated model's folder for ``noise``'s level (written the first time it is asked for)."""
        if noise.level not in self._written:
            means = compensated_means(self.model.means, noise.cepstrum, self.speech_mean, self.model.feat_params)
            self._written[noise.level] = write_means(self.model, means, self.folder / f"level{noise.level}")
        return self._written[noise.level]
