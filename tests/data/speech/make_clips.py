"""Write the speech clips the tests use (``python tests/data/speech/make_clips.py``; needs espeak-ng).

The tests never synthesize speech themselves: they read these committed clips, so the test command passes on
a machine that has only Python. Each clip is espeak-ng's raw output (digital silence between words and all),
resampled to 16 kHz mono, trimmed to 0.1 s of silence either side, rounded to 12-bit steps (the rounding noise,
about -77 dBFS, is far under the -50 dBFS microphone floor the tests add; exact zeros stay zeros) and stored as
16-bit FLAC, which keeps the 12 bits losslessly in about a third less room than 16 would take. ``CLIPS`` lists (text, voice, rate in words per minute).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CLIPS: tuple[tuple[str, str, int], ...] = (
    # listener, recognizer, pronunciations
    ("hello robot", "en-us", 170), ("hello robot", "en-gb", 170), ("stop following me", "en-us", 190),
    ("the subtask has three subtasks", "en-us+f3", 165), ("stop the robot", "en-gb-x-rp", 200),
    ("what is the weather like today", "en-us", 170), ("please call my mother tonight", "en-us", 170),
    ("emergency stop", "en-us", 170),
    ("it has two subtasks", "en-us", 150), ("grasp the zorblax", "en-us", 170),
    # teachbot listen
    ("move more left", "en-us", 150), ("the next subtask is grasp knife", "en-us", 150),
    ("teleoperation system follow me", "en-us+f3", 170), ("next step", "en-gb", 165), ("turn more down", "en-us", 175),
    # issue 15: what the typed grammar understands, spoken (voices and rates the calibration does not use)
    ("it consists of three steps", "en-us+m3", 160), ("the involved hand action is close gripper", "en-us+m3", 160),
    ("next subtask", "en-us+m3", 160), ("its main color should be green", "en-us+m3", 160),
    ("the next segment should belong to grasp knife", "en-us+m3", 160),
    ("good afternoon robot", "en-gb", 185), ("roll more left", "en-gb", 185), ("turn more down", "en-gb", 185),
    ("move slower", "en-gb", 185),
)


ENROLL_VOICE, ENROLL_RATE, ENROLL_COUNT = "en-us+m3", 160, 14
"""``enroll/``: the first ``ENROLL_COUNT`` of ``speech.enrollment.ENROLLMENT_SENTENCES`` said by one development
voice, with the ``sentences.txt`` that ``teachbot enroll`` reads."""


def clip_name(text: str, voice: str, rate: int) -> str:
    return f"{re.sub(r'[^a-z0-9]+', '_', text.lower()).strip('_')}__{re.sub(r'[^a-z0-9]+', '_', voice)}_{rate}.flac"


def main() -> int:
    import numpy as np
    import soundfile

    sys.path.insert(0, str(HERE.parents[2]))
    from teachbot.hardware.audio.signal import resample
    from teachbot.hardware.audio.tts import EspeakSynthesizer, VoiceSpec

    from teachbot.speech.enrollment import ENROLLMENT_SENTENCES

    enroll = HERE / "enroll"
    enroll.mkdir(exist_ok=True)
    said = [(s, ENROLL_VOICE, ENROLL_RATE, enroll / f"{i:02d}.flac")
            for i, s in enumerate(ENROLLMENT_SENTENCES[:ENROLL_COUNT])]
    (enroll / "sentences.txt").write_text("".join(f"{path.name}\t{s}\n" for s, _, _, path in said))
    total = 0
    for text, voice, rate, path in [(t, v, r, HERE / clip_name(t, v, r)) for t, v, r in CLIPS] + said:
        clip = resample(EspeakSynthesizer(VoiceSpec(voice, rate)).synthesize(text))
        loud = np.nonzero(np.abs(clip.samples) > 0)[0]
        keep = int(0.1 * clip.rate)
        samples = clip.samples[max(0, loud[0] - keep):loud[-1] + keep] if len(loud) else clip.samples
        samples = np.clip(np.round(samples.astype(np.float64) / 16.0) * 16.0, -32768, 32767).astype(np.int16)
        soundfile.write(str(path), samples, clip.rate, format="FLAC", subtype="PCM_16")
        total += path.stat().st_size
    print(f"{len(CLIPS) + len(said)} clips, {total / 1024:.0f} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
