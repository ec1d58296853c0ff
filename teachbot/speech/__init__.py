"""Speech understanding: the recognizers' grammars made from the typed grammar, and recognitions into intents.

One source: the stage grammars the recognizers get are generated from teachbot's Lark grammar
(``teachbot/grammar/teachbot.lark``) with the current vocabulary, for the families the stage takes
(``Grammar.stage_families``, from the stages), in small steps:

- ``jsgf.lark_to_jsgf``: the compiled Lark rules of the families → JSGF (PocketSphinx), free-text slots
  replaced by what can be said there (``grammars.slot_rules``: a name in §3.2.2's syntax, an object, a colour,
  a known name);
- ``jsgf.sentences`` / ``sampling``: the sentences of a grammar (the Vosk word list, tests, the benchmark);
- ``understanding.SpeechInput``: a recognizer kept in step with the dialogue's stage and names, and the same
  ``Grammar.parse`` as typed input on what it hears.

``evaluation`` and ``calibrate`` measure it on synthesized speech (``teachbot bench asr``).
The devices and engines (microphone, recognizers, text to speech) are in ``teachbot.hardware.audio``.
"""

from teachbot.speech.grammars import STOP_GRAMMAR, SpeechGrammars
from teachbot.speech.understanding import SpeechInput, Understood, describe_intent

__all__ = ["STOP_GRAMMAR", "SpeechGrammars", "SpeechInput", "Understood", "describe_intent"]
