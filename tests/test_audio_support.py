"""Shared helpers for the audio tests (no tests here): committed speech clips with a noise floor.

No test synthesizes speech: the clips are espeak-ng recordings committed under ``tests/data/speech``
(``make_clips.py`` there writes them), so the audio tests need no text-to-speech engine on the machine.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, Clip, add_noise_floor, add_noise_snr, pad, read_wav, \
    write_wav

SPEECH_DIR = Path(__file__).resolve().parent / "data" / "speech"

SMALL_JSGF = """#JSGF V1.0;
grammar small;
public <utterance> = <greeting> | <stop> | <follow> | <steps>;
<greeting> = (hello | hi) robot | good (morning | afternoon) robot;
<stop> = stop | stop the robot | emergency stop;
<follow> = teleoperation system follow me | stop following me;
<steps> = the (task | subtask) has (two | three | four) subtasks;
"""


def _clips_module():
    spec = importlib.util.spec_from_file_location("make_clips", SPEECH_DIR / "make_clips.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_CLIPS = _clips_module()


def recorded(text: str, voice: str = "en-us", rate: int = 170) -> Clip:
    """The committed clip of ``text`` by ``voice`` at ``rate`` wpm: raw synthesizer output at 16 kHz."""
    path = SPEECH_DIR / _CLIPS.clip_name(text, voice, rate)
    if not path.exists():
        raise FileNotFoundError(f"no committed clip {path.name}: add ({text!r}, {voice!r}, {rate}) to "
                                "tests/data/speech/make_clips.py and run it")
    return read_wav(path)


def recorded_wav(path: Path, text: str, voice: str = "en-us", rate: int = 170) -> Path:
    """The committed clip written as a plain 16-bit WAV file at ``path`` (digital silence and all)."""
    return write_wav(path, recorded(text, voice, rate))


def spoken(text: str, voice: str = "en-us", rate: int = 170, *, snr_db: float | None = None, seed: int = 0,
           lead_s: float = 0.5, tail_s: float = 0.8) -> Clip:
    """``text`` as recorded (``recorded``), padded, with a microphone-like floor (and noise at ``snr_db``)."""
    clip = pad(recorded(text, voice, rate), lead_s, tail_s)
    if snr_db is not None:
        clip = add_noise_snr(clip, snr_db, seed=seed)
    return add_noise_floor(clip, MIC_FLOOR_DBFS, seed=seed + 1)


def joined(*clips: Clip) -> Clip:
    return Clip(np.concatenate([c.samples for c in clips]), clips[0].rate)


class RecordedSynthesizer:
    """A synthesizer that says every line with committed clips (at least ``seconds`` long): what the robot says
    is not what these tests are about, and no text-to-speech engine may be needed to run them."""

    def __init__(self, seconds: float = 8.0) -> None:
        self.seconds = seconds

    def synthesize(self, text: str) -> Clip:
        pieces = [recorded("the subtask has three subtasks", "en-us+f3", 165), recorded("it has two subtasks", "en-us", 150)]
        out = [pieces[0]]
        while sum(len(p.samples) for p in out) < self.seconds * 16000:
            out.append(pieces[len(out) % 2])
        clip = joined(*out)
        return Clip(clip.samples[: max(1600, int(self.seconds * 16000))], clip.rate)
