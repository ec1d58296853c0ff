"""Shared helpers for the audio tests (no tests here): synthesized clips with a noise floor."""

from __future__ import annotations

import numpy as np

from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, Clip, add_noise_floor, add_noise_snr, pad, resample
from teachbot.hardware.audio.tts import EspeakSynthesizer, VoiceSpec

SMALL_JSGF = """#JSGF V1.0;
grammar small;
public <utterance> = <greeting> | <stop> | <follow> | <steps>;
<greeting> = (hello | hi) robot | good (morning | afternoon) robot;
<stop> = stop | stop the robot | emergency stop;
<follow> = teleoperation system follow me | stop following me;
<steps> = the (task | subtask) has (two | three | four) subtasks;
"""


def spoken(text: str, voice: str = "en-us", rate: int = 170, *, snr_db: float | None = None, seed: int = 0,
           lead_s: float = 0.5, tail_s: float = 0.8) -> Clip:
    """``text`` spoken by espeak-ng at 16 kHz, padded, with a microphone-like floor (and noise at ``snr_db``)."""
    clip = pad(resample(EspeakSynthesizer(VoiceSpec(voice, rate)).synthesize(text)), lead_s, tail_s)
    if snr_db is not None:
        clip = add_noise_snr(clip, snr_db, seed=seed)
    return add_noise_floor(clip, MIC_FLOOR_DBFS, seed=seed + 1)


def joined(*clips: Clip) -> Clip:
    return Clip(np.concatenate([c.samples for c in clips]), clips[0].rate)
