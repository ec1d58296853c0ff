"""Voice as the dialogue uses it: the speaker, and speech recognized through the active stage's grammar.

Glue between the dialogue manager and :mod:`teachbot.hardware.audio`; the speech
engines are imported only when a clip is first recognized or the microphone opens.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Callable, Iterator

from teachbot.intents import Expecting, Hearing

log = logging.getLogger(__name__)


class VoiceSide:
    """Recognizes clips and microphone speech into intents with the manager's current grammar and stage."""

    def __init__(self, vosk_model: str | None = None, voice_profile: str | None = None) -> None:
        self.vosk_model = vosk_model
        self.voice_profile = voice_profile
        self._recognizer = None
        self._speech = None
        self._grammar = None  # the Grammar object the speech input was built for
        self.lock = threading.Lock()  # the recognizer is not thread-safe

    def _speech_for(self, grammar, names: list[str]):
        from teachbot.hardware.audio import make_recognizer
        from teachbot.speech.understanding import SpeechInput

        if self._recognizer is None:
            self._recognizer = make_recognizer(self.vosk_model, voice_profile=self.voice_profile)
        if self._speech is None or self._grammar is not grammar:
            self._speech = SpeechInput(grammar, self._recognizer, names=names)
            self._grammar = grammar
        else:
            # names taught since (a subtask named in the introduction is said again in later stages): the
            # speech grammars only hear names they were given
            known = set(self._speech.grammars.names)
            new = [n for n in dict.fromkeys(" ".join(n.lower().split()) for n in names) if n and n not in known]
            if new:
                from teachbot.hardware.audio.base import AudioError

                try:
                    self._speech.learn(names=new)
                except AudioError:  # a name with no speakable form stays typed only
                    pass
        return self._speech

    def recognize_file(self, path: Path, grammar, stage: str, names: list[str]):
        """The intent of a WAV clip through ``stage``'s speech grammar, or None when nothing was caught."""
        return self.recognize_file_heard(path, grammar, stage, names)[0]

    def recognize_file_heard(self, path: Path, grammar, stage: str, names: list[str],
                             expecting: Expecting | None = None):
        """(intent or None, ``intents.Hearing`` with the recognizer's confidence) of a WAV clip; ``expecting``:
        what the dialogue waits for (heard first, ``SpeechInput.expect``)."""
        from teachbot.hardware.audio.microphone import recognize_file

        with self.lock:
            speech = self._speech_for(grammar, names)
            speech.set_stage(stage)
            speech.expect(expecting.families if expecting is not None else None)
            understood = speech.understand(recognize_file(self._recognizer, path, grammar=speech.main_grammar))
        return understood.intent, hearing_of(understood.recognition)

    def listen(self, current: Callable[[], tuple[object, str, list[str]]], speaker=None,
               source=None) -> Iterator[object]:
        """Intents heard (see ``listen_heard``, which gives the recognizer's confidence with each)."""
        for intent, _hearing in self.listen_heard(current, speaker=speaker, source=source):
            yield intent

    def listen_heard(self, current: Callable[[], tuple[object, str, list[str]]], speaker=None,
                     source=None) -> Iterator[tuple[object, object]]:
        """(intent, ``intents.Hearing``) for each utterance heard on the microphone (or ``source``, any
        ``AudioSource``), until it ends (intent ``None`` for speech that was not caught).

        ``current()`` gives the grammar, stage and names to listen with before each utterance, and optionally
        a fourth value, what the dialogue expects (``intents.Expecting`` or ``None``). A bad block of
        audio or a failure on one utterance loses that utterance only (the listener's ``errors``); listening
        goes on. Raises ``AudioUnavailable`` with one sentence when there is no microphone.
        """
        from teachbot.hardware.audio.base import AudioError
        from teachbot.hardware.audio.microphone import Listener, SoundDeviceSource
        from teachbot.speech.grammars import STOP_GRAMMAR

        grammar, stage, names, expecting = _current(current)
        speech = self._speech_for(grammar, names)
        speech.set_stage(stage)
        speech.expect(expecting.families if expecting is not None else None)
        listener = Listener(self._recognizer, speaker=speaker, main_grammar=speech.main_grammar,
                            stop_grammar=STOP_GRAMMAR)
        self.listener = listener
        for heard in listener.utterances(source if source is not None else SoundDeviceSource()):
            with self.lock:
                try:
                    intent = speech.understand(heard.recognition).intent
                except Exception as exc:  # one utterance lost, not the microphone
                    log.warning("an utterance could not be understood (%s)", exc)
                    intent = None
                hearing = hearing_of(heard.recognition)
                try:
                    grammar, stage, names, expecting = _current(current)
                    speech = self._speech_for(grammar, names)
                    speech.set_stage(stage)
                    speech.expect(expecting.families if expecting is not None else None)
                    listener.main_grammar = speech.main_grammar
                except AudioError as exc:  # keep the grammar that works
                    log.warning("the speech grammar could not follow the dialogue (%s)", exc)
            yield intent, hearing


def _current(current: Callable[[], tuple]) -> tuple[object, str, list[str], Expecting | None]:
    values = tuple(current())
    return (*values[:3], values[3] if len(values) > 3 else None)  # type: ignore[return-value]


def hearing_of(recognition) -> Hearing:
    """The dialogue's view of a recognition: spoken, with the engine's score and its margin over the threshold
    applied (``None`` when the engine gave none, and when a second pass took what the first refused: the
    dialogue then asks "is this right?" whatever the policy)."""
    import math

    def finite(value):
        return value if isinstance(value, float) and math.isfinite(value) else None

    if getattr(recognition, "second_pass", None) is not None:
        return Hearing(spoken=True, score=None, margin=None)
    score, threshold = finite(getattr(recognition, "score", None)), finite(getattr(recognition, "threshold", None))
    return Hearing(spoken=True, score=score,
                   margin=score - threshold if score is not None and threshold is not None else None)
