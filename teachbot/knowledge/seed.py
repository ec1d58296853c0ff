"""Seeding a fresh knowledge base with the reference's initial knowledge (§6.2.1) from ``vocab/``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from teachbot.errors import FormatError
from teachbot.knowledge.base import KnowledgeBase, ObjectRecord

SEED_FILE = "initial_knowledge.json"
SYMMETRIES = ("none", "half_turn", "round")


def seed_initial_knowledge(kb: KnowledgeBase, vocab_dir: Path,
                           slots: Callable[[str], dict | None] | None = None) -> None:
    path = Path(vocab_dir) / SEED_FILE
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != "teachbot-knowledge-seed/1":
        raise FormatError(path, "format", "is not teachbot-knowledge-seed/1")
    for obj in data.get("objects", []):
        if "name" not in obj:
            raise FormatError(path, "objects[].name")
        identity = [[0, 0, 0, 0, 0, 0, 1]]
        symmetry = obj.get("symmetry", "none")
        if symmetry not in SYMMETRIES:
            raise FormatError(path, "objects[].symmetry", f"must be one of {', '.join(SYMMETRIES)}")
        kb.add_object(ObjectRecord(name=obj["name"], color=obj.get("color"), roles=obj.get("roles"),
                                   places=list(obj.get("places", [])), identifiable=bool(obj.get("identifiable")),
                                   docking_poses=identity * int(obj.get("docking_poses", 0)),
                                   grasping_poses=identity * int(obj.get("grasping_poses", 0)),
                                   symmetry=symmetry))
    for task in data.get("tasks", []):
        kb.import_structure(task, slots=slots, learned=bool(task.get("learned")), goal=task.get("goal"))
