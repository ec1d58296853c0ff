"""Composition root: opens the knowledge base and builds the dialogue for the commands."""

from __future__ import annotations

import json
import os
from pathlib import Path

from teachbot.errors import FormatError
from teachbot.grammar import Vocabulary, load_grammar
from teachbot.grammar.vocabulary import DEFAULT_VOCAB_DIR
from teachbot.knowledge.base import KnowledgeBase
from teachbot.knowledge.seed import seed_initial_knowledge

DB_FILENAME = "teachbot.sqlite"


SEED_FEATURES = Path(__file__).resolve().parent / "hardware" / "seed_features.json"


def seed_visual_features(kb: KnowledgeBase, path: Path = SEED_FEATURES) -> None:
    """What the vision agent sees of the initially identifiable objects, so it can name them (§6.2.1)."""
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != "teachbot-visual-features/1" or not isinstance(data.get("objects"), dict):
        raise FormatError(path, "objects")
    for name, features in data["objects"].items():
        if kb.get_object(name) is not None:
            kb.set_object_attribute(name, "features", list(features))


def default_db_path() -> Path:
    from platformdirs import user_data_dir

    return Path(user_data_dir("teachbot", appauthor=False)) / DB_FILENAME


def open_knowledge_base(path: str | Path | None = None, vocab_dir: Path | None = None, *,
                        mode: str = "write") -> KnowledgeBase:
    """The knowledge base at ``path`` — a file, ``:memory:`` or a ``postgresql://`` address (default:
    ``$TEACHBOT_DB``, else the user's data directory) — seeded when new (§6.2.1).

    ``mode`` as :class:`KnowledgeBase`: ``"exclusive"`` for a teaching session, ``"read"`` to inspect."""
    vocab_dir = Path(vocab_dir) if vocab_dir else DEFAULT_VOCAB_DIR

    def seed(kb: KnowledgeBase) -> None:
        grammar = load_grammar(Vocabulary.load(vocab_dir))

        def slots(name: str):
            s = grammar.parse_name(name)
            return s.as_dict() if s else None

        seed_initial_knowledge(kb, vocab_dir, slots)
        seed_visual_features(kb)

    if path is None:
        path = os.environ.get("TEACHBOT_DB") or default_db_path()
    return KnowledgeBase(path if is_server_url(path) else Path(path) if str(path) != ":memory:" else path,
                         seed=seed, mode=mode)


def is_server_url(path) -> bool:
    """Whether ``path`` names a shared knowledge base on a PostgreSQL server."""
    from teachbot.knowledge.postgres import is_url

    return is_url(str(path))


def open_for_reading(db):
    """The knowledge base ``db`` (a file, a server address or None for the default), opened never to be
    written, so it works beside a teaching session; a first look at a new one creates it, seeded."""
    if db and is_server_url(db):
        from teachbot.knowledge.errors import NoKnowledgeBaseYet

        try:
            return open_knowledge_base(db, mode="read")
        except NoKnowledgeBaseYet:  # an empty database: create the base, seeded
            open_knowledge_base(db).close()
            return open_knowledge_base(db, mode="read")
    path = Path(db) if db else default_db_path()
    if str(path) != ":memory:" and (not path.exists() or path.stat().st_size == 0):
        open_knowledge_base(path).close()
    return open_knowledge_base(path, mode="read")


def robot_factory(gui: bool = False):
    """Makes the simulated robot for a scene (the simulator itself starts on first need)."""

    def make(scene: str, options):
        from teachbot.robot_side import RobotSide

        return RobotSide(scene, gui=gui, vision_noise=options.vision_noise, seed=options.seed)

    return make


def build_manager(kb: KnowledgeBase, options: dict[str, str] | None = None, *, vocab_dir: Path | None = None,
                  robot=None, gui: bool = False, vosk_model: str | None = None, voice_profile: str | None = None):
    """A dialogue manager on ``kb`` with run-time options given as strings (``--confirm``, ``@option``)."""
    from teachbot.dialogue.manager import DialogueManager

    from teachbot.voice_side import VoiceSide

    manager = DialogueManager(kb, vocab_dir=vocab_dir, robot=robot, robot_factory=robot_factory(gui),
                              voice=VoiceSide(vosk_model, voice_profile))
    for key, value in (options or {}).items():
        manager.set_option(key, value)
    return manager


def make_replayer(observer=None):
    from teachbot.dialogue.transcript import Replayer
    from teachbot.robot_side import check_scene

    return Replayer(make_manager=lambda db, options: build_manager(open_knowledge_base(db), options),
                    make_db=lambda db: open_knowledge_base(db).close(), observer=observer, check_scene=check_scene)


REPO_ROOT = Path(__file__).resolve().parents[1]
DEMO_TRANSCRIPT = REPO_ROOT / "transcripts" / "demo_lay_out_table.transcript"
