"""Voice in and out: speaker, recognizers, microphone, speech grammars.

Importing this package is cheap: the speech engines (pocketsphinx, pyttsx3,
sounddevice, vosk) are imported when an object that needs one is built.

What the dialogue uses:

- ``make_speaker(text_only=...) -> (speaker, note)``: ``speaker.speak(text)``,
  ``.stop()``, ``.is_speaking``, ``.wait()``; ``note`` is a one-line reason when
  the speaker is silent (no espeak-ng, no audio device).
- ``make_recognizer(vosk_model=None)``: PocketSphinx, or Vosk when a model folder
  is given (``--vosk-model`` / TEACHBOT_VOSK_MODEL).
- ``microphone.Listener(recognizer, speaker=..., main_grammar=..., stop_grammar=...).utterances(source)`` yields
  ``Heard`` utterances from ``SoundDeviceSource()``; ``WavFileSource`` feeds a file through the same path.

What the recognizers are given (stage grammars made from the typed grammar) and how what they hear becomes an
intent is speech understanding, in ``teachbot.speech``.
"""

from __future__ import annotations

import os
from typing import Mapping

from teachbot.hardware.audio.base import AudioError, AudioUnavailable, Recognition, Recognizer, Speaker, Timings

__all__ = ["AudioError", "AudioUnavailable", "Recognition", "Recognizer", "Speaker", "Timings", "VOICE_PROFILE_ENV",
           "make_recognizer", "make_speaker"]


VOICE_PROFILE_ENV = "TEACHBOT_VOICE_PROFILE"


def make_recognizer(vosk_model: str | None = None, environ: Mapping[str, str] | None = None,
                    min_score: float | None = None, voice_profile: str | None = None) -> Recognizer:
    """Vosk when a model folder is named (option or TEACHBOT_VOSK_MODEL), else PocketSphinx, adapted to the
    teacher's voice when a voice profile is named (option or TEACHBOT_VOICE_PROFILE; ``teachbot enroll``).

    A named but unusable Vosk model or voice profile raises ``AudioUnavailable`` with one sentence, rather than
    silently falling back, so the teacher learns the path is wrong.
    """
    from teachbot.hardware.audio.vosk_engine import VoskConfig, VoskRecognizer, vosk_model_path

    env = os.environ if environ is None else environ
    path = vosk_model_path(vosk_model, env)
    profile = voice_profile or env.get(VOICE_PROFILE_ENV) or None
    if profile and not os.path.isfile(profile):
        raise AudioUnavailable(f"there is no voice profile at {profile} (make one with 'teachbot enroll').")
    if path is not None:
        if profile:
            raise AudioUnavailable("a voice profile adapts PocketSphinx's model, not Vosk's: give one or the other.")
        return VoskRecognizer(VoskConfig(model_path=path))
    from teachbot.hardware.audio.pocketsphinx_engine import PocketSphinxConfig, PocketSphinxRecognizer

    if min_score is None:  # the calibrated thresholds, by the utterance's SNR (and whether a profile adapts it)
        return PocketSphinxRecognizer(PocketSphinxConfig.calibrated(profile))
    return PocketSphinxRecognizer(PocketSphinxConfig(min_score=min_score, min_score_by_snr=(),  # as given
                                                     voice_profile=profile))


def make_speaker(*, text_only: bool = False):
    """``(speaker, note)``: see ``teachbot.hardware.audio.tts.make_speaker``."""
    from teachbot.hardware.audio.tts import make_speaker as _make

    return _make(text_only=text_only)
