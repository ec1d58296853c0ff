"""The held-out clips heard as a teacher meets the recognizer: one voice a session, enrolled or not.

``teachbot bench asr`` hears its held-out clips with one recognizer, the voice and the noise changing every
clip. A teacher talks to a recognizer of their own for a whole session, in one room, and can enroll there first
(``teachbot enroll``). Here each held-out voice in each noise condition (its "room") gets a fresh recognizer
(``session``), and then a fresh one with the profile of an enrollment in that room (``enrolled``): the voice
reads ``speech.enrollment.ENROLLMENT_SENTENCES`` at ``ENROLL_RATE_WPM`` with the room's noise (``in_room``,
made as the clips' noise is, other seeds), through the same ``Enrollment`` the command uses. The clips are the
same in all three ways; the thresholds are the calibrated ones, for a recognizer with a profile those chosen on
enrolled calibration voices (``ENROLLED_MIN_SCORE_BY_SNR``), as ``make_recognizer`` takes them.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

ENROLL_RATE_WPM = 155
QUICK_SENTENCES = 6
QUICK_MIN_FRAMES = 300
SUMMARY_KEYS = ("clips", "in_grammar_clips", "oog_clips", "intent_accuracy", "sentence_accuracy", "oog_rejection",
                "per_voice", "per_voice_family", "per_stage", "per_noise")


def in_room(clip, room: str, *, seed: int):
    """``clip`` as the microphone hears it in ``room``: "floor" (the microphone's own noise) or "snrNN" (room noise
    NN dB under the speech, then the floor); the benchmark's held-out clips (``asr._render``) are made with it."""
    from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, add_noise_floor, add_noise_snr

    if room != "floor":
        clip = add_noise_snr(clip, float(room.removeprefix("snr")), seed=seed)
    return add_noise_floor(clip, MIC_FLOOR_DBFS, seed=seed + 1)


def enroll_voice(synthesizer, profile: Path, *, room: str = "floor", quick: bool = False):
    """Say the enrollment sentences with ``synthesizer`` (one voice at one rate) in ``room`` and learn its
    profile; the ``EnrollmentResult``."""
    from teachbot.hardware.audio.signal import pad, resample
    from teachbot.speech.enrollment import ENROLLMENT_SENTENCES, Enrollment

    sentences = ENROLLMENT_SENTENCES[:QUICK_SENTENCES] if quick else ENROLLMENT_SENTENCES
    enrollment = Enrollment(min_frames=QUICK_MIN_FRAMES) if quick else Enrollment()
    for i, sentence in enumerate(sentences):
        clip = in_room(pad(resample(synthesizer.synthesize(sentence), 16000), 0.3, 0.3), room, seed=900 + 2 * i)
        enrollment.add(clip.samples, sentence)
    return enrollment.finish(profile)


def by_session(clips) -> dict[tuple[str, str], list]:
    """The clips of each teacher in each room: (voice, noise condition) → clips."""
    out: dict[tuple[str, str], list] = {}
    for clip in clips:
        out.setdefault((clip.condition.voice_label, clip.condition.noise), []).append(clip)
    return out


def hear_by_session(clips, families, progress, *, run_held_out, synthesizer, enroll: bool, quick: bool = False
                    ) -> tuple[list[dict], dict]:
    """Rows as ``run_held_out(experiment, clips, progress)`` gives them (``asr.run_held_out``), each voice in each
    room heard by a recognizer of its own (with the profile of an enrollment in that room when ``enroll``); and
    what each enrollment learned from. ``synthesizer(engine, voice, rate_wpm)`` says the enrollment sentences."""
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig
    from teachbot.hardware.audio.speaker_adaptation import AdaptationError
    from teachbot.speech.evaluation import Experiment

    rows: list[dict] = []
    enrollments: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="teachbot-bench-enroll-") as tmp:
        for (label, room), session_clips in by_session(clips).items():
            profile = None
            if enroll:
                c = session_clips[0].condition
                try:
                    result = enroll_voice(synthesizer(c.engine, c.voice, ENROLL_RATE_WPM),
                                          Path(tmp) / f"{len(enrollments)}.mllr", room=room, quick=quick)
                except AdaptationError as exc:  # as the command would say it; the teacher goes on without
                    enrollments[f"{label}/{room}"] = {"failed": str(exc)}
                else:
                    profile = str(result.profile)
                    enrollments[f"{label}/{room}"] = {
                        "recordings_used": result.used, "refused": len(result.refused), "speech_s": result.speech_s,
                        "fit_before": result.fit_before, "fit_after": result.fit_after}
            exp = Experiment.build(config=PocketSphinxConfig.calibrated(profile), stage_families=families,
                                   per_stage=0, oog=0)
            rows += run_held_out(exp, session_clips, None)
            if progress:
                progress(f"asr held-out by session{' (enrolled)' if enroll else ''}: {label} in {room}, "
                         f"{len(session_clips)} clips")
    return rows, enrollments


def summary(full: dict) -> dict:
    """The accuracy figures of an ``asr.summarize_held_out`` result."""
    return {k: full[k] for k in SUMMARY_KEYS}
