"""`teachbot enroll DIR -o PROFILE`: learn a teacher's voice from recordings of known sentences.

``teachbot enroll --microphone -o PROFILE`` asks for each sentence and hears it from the microphone;
``teachbot enroll --sentences`` prints the sentences to record. DIR holds the recordings (WAV or FLAC, any rate,
mono or stereo) and ``sentences.txt`` (``FILE<TAB>sentence`` per line). The profile is then given to the
teaching session or ``listen`` with ``--voice-profile`` (or TEACHBOT_VOICE_PROFILE).
"""

from __future__ import annotations

from pathlib import Path

from teachbot.errors import TeachbotError


def run(args) -> int:
    from teachbot.speech.enrollment import ENROLLMENT_SENTENCES

    if args.sentences:
        for sentence in ENROLLMENT_SENTENCES:
            print(sentence)
        return 0
    if not (args.recordings or args.microphone) or not args.output or (args.recordings and args.microphone):
        raise TeachbotError("give the folder of recordings or --microphone, and the profile to write: teachbot "
                            "enroll DIR -o FILE, or teachbot enroll --microphone -o FILE (teachbot enroll "
                            "--sentences lists what to say).")
    profile = Path(args.output)
    folder = Path(args.recordings) if args.recordings else None
    if folder is not None and not folder.is_dir():
        raise TeachbotError(f"{folder} is not a folder of recordings.")
    if profile.exists() and not profile.is_file():
        raise TeachbotError(f"{profile} is a folder, not a profile file.")

    from teachbot.hardware.audio.base import AudioUnavailable
    from teachbot.hardware.audio.speaker_adaptation import AdaptationError, read_transform

    if profile.is_file():
        try:
            read_transform(profile)
        except AdaptationError:
            raise TeachbotError(f"{profile} exists and is not a voice profile; it is left as it is "
                                f"(name another file with -o).") from None
    try:
        if folder is None:
            result = _from_microphone(profile)
        else:
            result = _from_folder(folder, profile)
    except (AdaptationError, AudioUnavailable) as exc:
        raise TeachbotError(str(exc)) from None
    print(f"Learned your voice from {result.used} recordings ({result.speech_s:.0f} s of speech); "
          f"{len(result.refused)} refused.")
    print(f"The model now fits your recordings {'better' if result.fit_after > result.fit_before else 'no better'} "
          f"(alignment score per frame {result.fit_before:.0f} before, {result.fit_after:.0f} after).")
    print(f"Wrote {result.profile}; use it with --voice-profile {result.profile}")
    return 0


def _from_microphone(profile: Path):
    from teachbot.hardware.audio.microphone import SoundDeviceSource
    from teachbot.speech.enrollment import ENROLLMENT_SENTENCES, Enrollment, record_sentences

    SoundDeviceSource.check()
    enrollment = Enrollment()
    print(f"Read each sentence aloud when it appears ({len(ENROLLMENT_SENTENCES)} in all, about two minutes), "
          f"where you will teach: the room's noise is learned with your voice.")
    record_sentences(SoundDeviceSource, ENROLLMENT_SENTENCES, enrollment, print)
    return enrollment.finish(profile)


def _from_folder(folder: Path, profile: Path):
    from teachbot.hardware.audio.base import AudioError
    from teachbot.hardware.audio.microphone import has_digital_silence
    from teachbot.hardware.audio.signal import MIC_FLOOR_DBFS, SAMPLE_RATE, add_noise_floor, pad, read_wav, resample
    from teachbot.speech.enrollment import Enrollment, read_recordings_list

    listing = read_recordings_list(folder)
    enrollment = Enrollment()
    for path, sentence in listing:
        try:
            clip = resample(read_wav(path), SAMPLE_RATE)
        except (AudioError, OSError) as exc:
            print(f"skipped {path.name}: {exc}")
            continue
        if has_digital_silence(clip):  # synthesized speech: a microphone never gives exact zeros
            clip = add_noise_floor(pad(clip, 0.3, 0.3), MIC_FLOOR_DBFS, seed=0)
        missing = enrollment.missing_words(sentence.lower())
        if missing:
            print(f"skipped {path.name}: the recognizer does not know the word(s) {', '.join(missing)}.")
            continue
        if not enrollment.add(clip.samples, sentence):
            print(f"skipped {path.name}: it does not sound like '{sentence}'.")
    return enrollment.finish(profile)
