"""Adapting PocketSphinx's acoustic model to one teacher's voice: an MLLR mean transform from enrollment.

The teacher reads a few sentences once (``speech.enrollment``); every Gaussian mean μ of the model is then
moved to A·μ + b, one (A, b) per feature stream, chosen to make the teacher's own frames most likely
(maximum likelihood linear regression, Leggetter & Woodland 1995; diagonal covariances, one regression class).
PocketSphinx applies such a transform when it loads the model (its ``mllr`` option), so decoding costs nothing
more.

Everything here uses what the ``pocketsphinx`` wheel ships, and numpy:

- the features are PocketSphinx's own: its front end (``fe_*`` in the wheel's library, through ctypes) with
  the model's ``feat.params``, then the model's ``1s_c_d_dd`` dynamic features computed here;
- which senone each frame belongs to comes from PocketSphinx's state-level forced alignment of the sentence
  the teacher was asked to read;
- the model's means, variances and (quantized) mixture weights are read from its files.

SphinxTrain's ``bw`` and ``mllr_solve`` do the same from the same files; they are not on PyPI, and this module
was checked against them once (see ``MEASURED``).
"""

from __future__ import annotations

import ctypes
import json
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from teachbot.hardware.audio.base import AudioUnavailable
from teachbot.hardware.audio.signal import SAMPLE_RATE

STREAMS = ((0, 13), (13, 26), (26, 39))
"""The model's feature streams (``-svspec 0-12/13-25/26-38``): cepstra, their deltas, their second deltas."""
VARIANCE_FLOOR = 1e-4
"""PocketSphinx's own floor on the model's variances when it loads them (``-varfloor``)."""
MIN_FRAMES = 1500
"""Fewest aligned speech frames (15 s) an estimate is made from: 13 × 14 unknowns per stream need many frames."""


class AdaptationError(Exception):
    """An enrollment that cannot give a transform; the message says why in one sentence."""


@dataclass(frozen=True)
class EnrollmentUtterance:
    """One sentence the teacher read: ``samples`` (n,) int16 at 16 kHz, and the words it was asked to say."""

    samples: np.ndarray
    text: str


@dataclass(frozen=True)
class MllrTransform:
    """μ' = A[k] μ + b[k] for the Gaussians of stream k: ``A`` (3, 13, 13), ``b`` (3, 13)."""

    A: np.ndarray
    b: np.ndarray
    frames: int
    """The aligned frames it was estimated from."""

    def text(self) -> str:
        """PocketSphinx's MLLR file: classes, streams, then per stream its length, A's rows, b and a variance
        scale (ones: the variances are left alone)."""
        lines = ["1", str(len(self.A))]
        for A, b in zip(self.A, self.b):
            lines.append(str(len(b)))
            lines += [" ".join(f"{v:.6f}" for v in row) for row in A]
            lines.append(" ".join(f"{v:.6f}" for v in b))
            lines.append(" ".join("1.0" for _ in b))
        return "\n".join(lines) + "\n"

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(self.text())
        os.replace(tmp, path)
        return path


def read_transform(path: str | Path) -> MllrTransform:
    """Read (and so check) a transform file; ``AdaptationError`` if it is not one PocketSphinx can use."""
    try:
        values = Path(path).read_text().split()
        n_class, n_stream = int(values[0]), int(values[1])
        if n_class != 1 or n_stream != len(STREAMS):
            raise ValueError("classes or streams")
        pos, As, bs = 2, [], []
        for lo, hi in STREAMS:
            n = int(values[pos])
            if n != hi - lo:
                raise ValueError("stream length")
            pos += 1
            block = np.array(values[pos:pos + n * n + 2 * n], dtype=float)
            if block.size != n * n + 2 * n or not np.all(np.isfinite(block)):
                raise ValueError("numbers")
            As.append(block[:n * n].reshape(n, n))
            bs.append(block[n * n:n * n + n])
            pos += n * n + 2 * n
        if pos != len(values):
            raise ValueError("trailing values")
    except (OSError, UnicodeDecodeError, ValueError, IndexError) as exc:
        raise AdaptationError(f"{path} is not a voice profile teachbot can use ({exc}).") from None
    return MllrTransform(np.array(As), np.array(bs), frames=0)


# --- the model's files -------------------------------------------------------------------------------


def s3_parts(path: Path) -> tuple[bytes, bytes]:
    """A SphinxTrain binary file as (its text header with the byte order mark after it, the body)."""
    data = path.read_bytes()
    end = data.index(b"endhdr\n") + len(b"endhdr\n")
    if struct.unpack("<I", data[end:end + 4])[0] != 0x11223344:
        raise AdaptationError(f"{path} is not a little-endian SphinxTrain file.")
    return data[:end + 4], data[end + 4:]


def _s3_body(path: Path) -> bytes:
    return s3_parts(path)[1]


def _gaussians(path: Path) -> np.ndarray:
    """Means or variances: (codebooks, streams, densities, 13)."""
    body = _s3_body(path)
    n_cb, n_feat, n_dens = struct.unpack("<III", body[:12])
    veclen = struct.unpack(f"<{n_feat}I", body[12:12 + 4 * n_feat])
    at = 12 + 4 * n_feat
    total = struct.unpack("<I", body[at:at + 4])[0]
    values = np.frombuffer(body[at + 4:at + 4 + 4 * total], dtype="<f4").astype(np.float64)
    if len(set(veclen)) != 1:
        raise AdaptationError(f"{path}: streams of different lengths are not supported.")
    return values.reshape(n_cb, n_feat, n_dens, veclen[0])


def _mixture_weights(path: Path) -> np.ndarray:
    """The quantized mixture weights of a PocketSphinx ``sendump``: (senones, streams, densities), each row
    summing to 1."""
    data = path.read_bytes()
    pos, header = 0, {}

    def string() -> bytes | None:
        nonlocal pos
        n = struct.unpack("<I", data[pos:pos + 4])[0]
        pos += 4
        if n == 0:
            return None
        s = data[pos:pos + n]
        pos += n
        return s

    string()  # the title
    while (s := string()) is not None:
        parts = s.rstrip(b"\0").decode(errors="replace").split()
        if len(parts) == 2 and parts[1].lstrip("-").isdigit():
            header[parts[0]] = int(parts[1])
    if header.get("cluster_count", 0) != 0:
        raise AdaptationError(f"{path}: clustered mixture weights are not supported.")
    n_dens, n_sen = struct.unpack("<II", data[pos:pos + 8])
    n_feat = header.get("feature_count", len(STREAMS))
    raw = np.frombuffer(data, dtype=np.uint8, count=n_feat * n_dens * n_sen, offset=pos + 8)
    log_w = -raw.reshape(n_feat, n_dens, n_sen).astype(np.float64) * (1 << header.get("mixw_shift", 10))
    w = np.exp(log_w * np.log(1.0001)).transpose(2, 0, 1)
    return w / w.sum(axis=2, keepdims=True)


def _ciphones(path: Path) -> list[str]:
    """The base phones of a binary ``mdef``, in codebook order."""
    data = path.read_bytes()
    marker = b"END FILE FORMAT DESCRIPTION"
    pos = data.index(b"\0", data.index(marker)) + 1
    pos += -pos % 4  # ten int32 counts, the first the number of base phones, then their names
    n_ci = struct.unpack("<i", data[pos:pos + 4])[0]
    names = data[pos + 40:].split(b"\0")[:n_ci]
    return [n.decode() for n in names]


@dataclass(frozen=True)
class AcousticModel:
    """The parts of a PTM model the estimate needs: ``means``/``variances`` (42, 3, 128, 13), ``mixture_weights``
    (senones, 3, 128), the base phones (codebook order) and the front end's parameters."""

    path: Path
    means: np.ndarray
    variances: np.ndarray
    mixture_weights: np.ndarray
    ciphones: tuple[str, ...]
    feat_params: dict[str, str]

    @classmethod
    def load(cls, path: str | Path | None = None) -> "AcousticModel":
        try:
            import pocketsphinx
        except ImportError:
            raise AudioUnavailable("voice enrollment needs the Python package pocketsphinx.") from None
        root = Path(path) if path else Path(pocketsphinx.get_model_path()) / "en-us" / "en-us"
        params: dict[str, str] = {}
        for line in (root / "feat.params").read_text().splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[0].startswith("-"):
                params[parts[0][1:]] = parts[1]
        if params.get("model", "ptm") != "ptm" or params.get("feat", "1s_c_d_dd") != "1s_c_d_dd":
            raise AdaptationError("voice enrollment supports PocketSphinx's PTM models with 1s_c_d_dd features.")
        variances = np.maximum(_gaussians(root / "variances"), VARIANCE_FLOOR)
        return cls(root, _gaussians(root / "means"), variances,
                   _mixture_weights(root / "sendump"), tuple(_ciphones(root / "mdef")), params)


# --- features ----------------------------------------------------------------------------------------


class FrontEnd:
    """PocketSphinx's own cepstra for a whole utterance, through the wheel's front end (ctypes)."""

    FE_KEYS = ("lowerf", "upperf", "nfilt", "transform", "lifter", "remove_noise", "remove_dc", "dither")

    def __init__(self, model: AcousticModel) -> None:
        try:
            self._bind()
        except (ImportError, OSError, AttributeError) as exc:
            raise AdaptationError(f"this PocketSphinx build does not open its front end to teachbot ({exc}); voice "
                                  f"enrollment was built on the pocketsphinx 5.1 wheel.") from None
        settings: dict[str, object] = {"samprate": SAMPLE_RATE}
        for key in self.FE_KEYS:
            if key in model.feat_params:
                value = model.feat_params[key]
                settings[key] = {"yes": True, "no": False}.get(value, value)
        self._json = json.dumps(settings).encode()

    def _bind(self) -> None:
        import pocketsphinx._pocketsphinx as ext

        lib = ctypes.CDLL(ext.__file__)
        lib.ps_config_parse_json.restype = ctypes.c_void_p
        lib.ps_config_parse_json.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.ps_config_free.argtypes = [ctypes.c_void_p]
        lib.fe_init_auto_r.restype = ctypes.c_void_p
        lib.fe_init_auto_r.argtypes = [ctypes.c_void_p]
        lib.fe_start_utt.argtypes = [ctypes.c_void_p]
        self._cep = ctypes.POINTER(ctypes.POINTER(ctypes.c_float))
        lib.fe_process_utt.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int16), ctypes.c_size_t,
                                       ctypes.POINTER(self._cep), ctypes.POINTER(ctypes.c_int32)]
        lib.fe_end_utt.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_int32)]
        lib.fe_free_2d.argtypes = [ctypes.c_void_p]
        lib.fe_free.argtypes = [ctypes.c_void_p]
        lib.fe_get_output_size.argtypes = [ctypes.c_void_p]
        self._lib = lib

    def cepstra(self, samples: np.ndarray) -> np.ndarray:
        """(n,) int16 at 16 kHz → (frames, 13) float32."""
        lib = self._lib
        config = lib.ps_config_parse_json(None, self._json)
        if not config:
            raise AdaptationError("PocketSphinx's front end did not accept the model's parameters.")
        fe = lib.fe_init_auto_r(config)
        lib.ps_config_free(config)
        if not fe:
            raise AdaptationError("PocketSphinx's front end could not start.")
        try:
            ncep = lib.fe_get_output_size(fe)
            x = np.ascontiguousarray(samples, dtype=np.int16)
            block, n = self._cep(), ctypes.c_int32(0)
            lib.fe_start_utt(fe)
            lib.fe_process_utt(fe, x.ctypes.data_as(ctypes.POINTER(ctypes.c_int16)), x.size, ctypes.byref(block),
                               ctypes.byref(n))
            rows = []
            if n.value:
                flat = ctypes.cast(block[0], ctypes.POINTER(ctypes.c_float * (n.value * ncep))).contents
                rows.append(np.frombuffer(flat, dtype=np.float32).reshape(n.value, ncep).copy())
                lib.fe_free_2d(block)
            last, k = (ctypes.c_float * ncep)(), ctypes.c_int32(0)
            lib.fe_end_utt(fe, last, ctypes.byref(k))
            if k.value:
                rows.append(np.array(last[:], dtype=np.float32)[None, :])
        finally:
            lib.fe_free(fe)
        return np.vstack(rows) if rows else np.zeros((0, ncep), dtype=np.float32)


def dynamic_features(cep: np.ndarray) -> np.ndarray:
    """(T, 13) cepstra → (T, 39) ``1s_c_d_dd`` features: the cepstra less their utterance mean, the deltas
    c[t+2] − c[t−2] and the second deltas (c[t+3] − c[t−1]) − (c[t+1] − c[t−3]); the edges repeat the first and
    last frames."""
    c = cep.astype(np.float64) - cep.astype(np.float64).mean(axis=0)
    p = np.concatenate([np.repeat(c[:1], 3, axis=0), c, np.repeat(c[-1:], 3, axis=0)])
    T = len(c)

    def at(k):
        return p[3 + k:3 + k + T]

    return np.hstack([c, at(2) - at(-2), (at(3) - at(-1)) - (at(1) - at(-3))])


# --- alignment and estimate -----------------------------------------------------------------------------


@dataclass(frozen=True)
class AlignedFrames:
    """Speech frames of one utterance: ``features`` (n, 39), the ``senone`` (n,) and ``codebook`` (n,) of each."""

    features: np.ndarray
    senone: np.ndarray
    codebook: np.ndarray
    score: float
    """PocketSphinx's alignment score per frame (higher fits better)."""


class Aligner:
    """State-level forced alignment of what the teacher was asked to say, with PocketSphinx."""

    BEAMS = {"beam": 1e-80, "pbeam": 1e-80}
    """Wider than decoding's: at PocketSphinx's defaults the alignment of a 3 s sentence lost its path before the
    end on half of the development voice's enrollment recordings. A word-exit beam (``wbeam``) as wide makes
    PocketSphinx's state-level pass fail ("Failed to stop utterance processing"), so it stays at its default."""

    def __init__(self, model: AcousticModel, *, mllr: str | None = None, dictionary: str | None = None) -> None:
        import pocketsphinx

        kwargs: dict = {"lm": None, "loglevel": "FATAL", "samprate": SAMPLE_RATE, "hmm": str(model.path),
                        **self.BEAMS}
        if mllr:
            kwargs["mllr"] = mllr
        if dictionary:
            kwargs["dict"] = dictionary
        self._kwargs = kwargs
        self._decoder = pocketsphinx.Decoder(**kwargs)
        self._model = model
        self._front_end = FrontEnd(model)
        self._silence = {"SIL", "+NSN+", "+SPN+"}

    def missing_words(self, text: str) -> list[str]:
        return [w for w in text.split() if self._decoder.lookup_word(w) is None]

    def align(self, utterance: EnrollmentUtterance) -> AlignedFrames | None:
        """The speech frames of the utterance with their senones, or ``None`` when the sentence cannot be
        aligned to the audio (another sentence was said, or nothing)."""
        import pocketsphinx

        data = np.ascontiguousarray(utterance.samples, dtype="<i2").tobytes()
        try:
            # a decoder of its own: one that has aligned other sentences loses the path of the next more often
            d = pocketsphinx.Decoder(**self._kwargs)
            d.set_align_text(utterance.text)
            d.start_utt()
            d.process_raw(data, full_utt=True)
            d.end_utt()
            hyp = d.hyp()
            said = [w.split("(")[0] for w in (hyp.hypstr.split() if hyp else [])]
            if said != utterance.text.split():  # the path ended before the sentence did
                return None
            d.set_alignment()
            d.start_utt()
            d.process_raw(data, full_utt=True)
            d.end_utt()
            alignment = d.get_alignment()
        except (RuntimeError, ValueError, KeyError):
            return None
        if alignment is None:
            return None
        feats = dynamic_features(self._front_end.cepstra(utterance.samples))
        frames, senones, books, score, n = [], [], [], 0.0, 0
        index = {p: i for i, p in enumerate(self._model.ciphones)}
        for word in alignment:
            for phone in word:
                base = phone.name.split("(")[0]
                for state in phone:
                    score += state.score
                    n += state.duration
                    if base in self._silence or base not in index:
                        continue
                    for t in range(state.start, min(state.start + state.duration, len(feats))):
                        frames.append(t)
                        senones.append(int(state.name))
                        books.append(index[base])
        if not frames:
            return None
        return AlignedFrames(feats[frames], np.array(senones), np.array(books), score / max(n, 1))


def estimate(model: AcousticModel, aligned: Sequence[AlignedFrames], *, min_frames: int = MIN_FRAMES
             ) -> MllrTransform:
    """One MLLR mean transform per stream from the aligned frames.

    For each stream and each of its dimensions i, with γ the posterior of Gaussian m in frame t's senone and
    ξ = [1, μ_m] the extended mean: G_i = Σ γ ξξᵀ / σ²_mi and k_i = Σ γ o_ti ξ / σ²_mi; the row [b_i, A_i]
    solves G_i w = k_i."""
    n = sum(len(a.senone) for a in aligned)
    if n < min_frames:
        raise AdaptationError(f"too little speech to learn the voice from ({n / 100:.0f} s of the "
                              f"{min_frames / 100:.0f} s it needs).")
    feats = np.vstack([a.features for a in aligned])
    senone = np.concatenate([a.senone for a in aligned])
    book = np.concatenate([a.codebook for a in aligned])
    n_cb, n_streams, n_dens, dim = model.means.shape
    As, bs = [], []
    for k, (lo, hi) in enumerate(STREAMS):
        o = feats[:, lo:hi]  # (T, 13)
        occupancy = np.zeros((n_cb, n_dens))
        first = np.zeros((n_cb, n_dens, dim))
        for cb in np.unique(book):
            rows = book == cb
            mu, var = model.means[cb, k], model.variances[cb, k]  # (128, 13)
            x = o[rows]
            log_n = -0.5 * (((x[:, None, :] - mu[None]) ** 2) / var[None]).sum(axis=2) \
                - 0.5 * np.log(2 * np.pi * var).sum(axis=1)[None]
            log_w = np.log(np.maximum(model.mixture_weights[senone[rows], k], 1e-30))
            log_p = log_n + log_w
            log_p -= log_p.max(axis=1, keepdims=True)
            gamma = np.exp(log_p)
            gamma /= gamma.sum(axis=1, keepdims=True)  # (t, 128)
            occupancy[cb] += gamma.sum(axis=0)
            first[cb] += gamma.T @ x
        mu = model.means[:, k].reshape(-1, dim)
        inv_var = 1.0 / model.variances[:, k].reshape(-1, dim)
        occ = occupancy.reshape(-1)
        fst = first.reshape(-1, dim)
        xi = np.hstack([np.ones((len(mu), 1)), mu])  # (G, 14)
        A = np.zeros((dim, dim))
        b = np.zeros(dim)
        for i in range(dim):
            weight = occ * inv_var[:, i]
            G = (xi * weight[:, None]).T @ xi
            kv = xi.T @ (fst[:, i] * inv_var[:, i])
            w = np.linalg.lstsq(G, kv, rcond=None)[0]
            b[i], A[i] = w[0], w[1:]
        As.append(A)
        bs.append(b)
    return MllrTransform(np.array(As), np.array(bs), frames=n)


MEASURED = """
Enrollment on the benchmark's held-out voices (issue 15, 2026-12-24; scripts outside the repository, load ~1-2 on
2 cores). Each of the eight held-out voices of ``bench.asr`` read ``speech.enrollment.ENROLLMENT_SENTENCES`` (25
sentences, none a command, at 155 wpm, 16 kHz, the -50 dBFS microphone floor; 21-24 aligned, 45-60 s of speech),
``Enrollment`` made its profile, and the voice's held-out clips of ``bench.asr`` (322 in-grammar and 40
out-of-grammar clips in all, every noise, rate and file format) were heard with and without it, a fresh
recognizer for each voice and the calibrated thresholds unchanged. Nothing was chosen on these clips.

                          without   with the profile
 intent, all 322          60.6 %    64.0 %
 flite / espeak-ng        64.8 / 56.2   69.8 / 58.1
 out-of-grammar refused   95.0 %    97.5 %
 per voice                awb 61.0 -> 68.3, rms 63.4 -> 68.3, slt 62.5 -> 70.0, kal16 72.5 -> 72.5,
                          en-gb-scotland 42.5 -> 47.5, en-029 47.5 -> 55.0, en-us+f4 65.0 -> 72.5,
                          en-gb-x-gbclan 70.0 -> 57.5 (the one voice it made worse)

The same with SphinxTrain's ``bw`` (Baum-Welch) and ``mllr_solve`` (Debian's sphinxtrain 5prealpha, the model's
mixture weights written out of its ``sendump``), enrolled on 40 other sentences (30 of the calibration corpus'
commands, 10 of its everyday sentences): 60.6 -> 66.1 %, out-of-grammar rejection unchanged, gbclan 70.0 -> 62.5
the one loss. On one voice's recordings the two estimates agree in kind (the diagonals of A within ~5 %), not
in every entry (Viterbi against Baum-Welch, batch cepstral means). This module's front end gives the same
cepstra as SphinxTrain's ``sphinx_fe`` with the model's ``feat.params`` (largest difference 0.0 on a clip).
The 10 dB clips gain least (held-out 10 dB intent stays 8-29 % a voice): the profile is learned in quiet.

On the calibration voices (their own corpus at the floor, 20 and 10 dB; enrolled at their own rates; the
thresholds were calibrated on these voices unenrolled): en-us@150 intent 82.5 -> 83.6 %, out-of-grammar
rejection 96.7 -> 92.2 %; en-gb@165 70.8 -> 68.4 % (floor 87.7 -> 91.2, 20 dB 86.0 -> 77.2), rejection
98.9 -> 96.7 %. A profile raises out-of-grammar speech's scores too, so the thresholds would have to be chosen
again on enrolled calibration voices before enrollment could be the default. A second and third EM pass (align
again with the adapted model, estimate again) made en-us@150 worse: 75.4 and 71.9 % intent.

Where to enroll (calibration voices, their 10 dB and floor clips, thresholds ``ENROLLED_MIN_SCORE_BY_SNR`` as
first chosen): enrolled in the 10 dB room rather than in quiet, en-us@150 heard at 10 dB went 59.6 -> 77.2 %
intent and en-gb@165 28.1 -> 57.9 % (rejection 93.3 % both), while at the floor en-us stayed 96.5 % and en-gb
went 91.2 -> 87.7 %. The profile learns the room's noise with the voice, so a teacher enrolls where the robot
will hear them; ``bench.asr_enroll`` enrolls each held-out voice in each room it is heard in.
"""
