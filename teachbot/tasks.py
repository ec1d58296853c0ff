"""Task structures (``teachbot-task/1``) from a file, the knowledge base or the bundled examples.

Also the glue between the grammar (subtask names → slots) and the learner, which never
imports the grammar itself.
"""

from __future__ import annotations

from pathlib import Path

from teachbot.errors import TeachbotError
from teachbot.grammar import parse_name
from teachbot.jsonfile import read_json_file
from teachbot.knowledge.errors import KnowledgeBaseError
from teachbot.learning.task import Slots, TaskStructure, task_from_dict

_TASKS_DIR = Path(__file__).resolve().parent / "data" / "tasks"


def slots_from_name(name: str) -> Slots | None:
    """The learner's Slots of a subtask name, through ``teachbot.grammar.parse_name``."""
    parsed = parse_name(name)
    if parsed is None:
        return None
    return Slots(action=parsed.action, dir_prep=parsed.dir_prep, modifier=parsed.modifier,
                 object=parsed.object, source=parsed.source, target=parsed.target)


def _slots_from_dict(raw: dict | None) -> Slots | None:
    if not raw or not any(raw.values()):
        return None
    return Slots(**{k: raw.get(k) for k in ("action", "dir_prep", "modifier", "object", "source", "target")})


def _task_from_knowledge_base(name: str, db) -> TaskStructure | None:
    """The task called ``name`` in the knowledge base (read only, never created), with its slots."""
    from teachbot.app import default_db_path, open_knowledge_base
    path = Path(db) if db else default_db_path()
    if not path.is_file():
        return None
    try:
        kb = open_knowledge_base(path, mode="read")
    except KnowledgeBaseError:
        return None
    try:
        record = kb.find_task(name)
        if record is None:
            return None
        data = {"format": "teachbot-task/1", **record.root.to_structure(with_slots=True)}
    finally:
        kb.close()
    stored: dict[str, Slots | None] = {}

    def collect(node: dict) -> None:
        stored[" ".join(node["name"].split())] = _slots_from_dict(node.get("slots"))
        for child in node.get("children", []):
            collect(child)

    collect(data)
    return task_from_dict(data, lambda n: stored.get(n) or slots_from_name(n), f"knowledge base task '{name}'")


def load_task(spec: str, db=None) -> TaskStructure:
    """A task from a `teachbot-task/1` file, the knowledge base, or a bundled task structure."""
    return load_task_with_source(spec, db)[0]


def load_task_with_source(spec: str, db=None) -> tuple[TaskStructure, str]:
    """(the task, which definition it is): a file given by its path; else the task of that name the
    knowledge base holds (what the teacher taught); else the bundled example of that name."""
    path = Path(spec)
    if path.is_file():
        return task_from_dict(read_json_file(path, "task structure"), slots_from_name, path), f"the file {path}"
    name = " ".join(spec.split())
    if not spec.endswith(".json"):
        task = _task_from_knowledge_base(name, db)
        if task is not None:
            return task, f"the task '{name}' of the knowledge base {db or 'in your data directory'}"
    candidate = _TASKS_DIR / f"{'_'.join(spec.lower().split()).removesuffix('.json')}.json"
    if candidate.is_file():
        return (task_from_dict(read_json_file(candidate, "task structure"), slots_from_name, candidate),
                f"the bundled example '{candidate.stem.replace('_', ' ')}'")
    known = ", ".join(sorted(p.stem.replace("_", " ") for p in _TASKS_DIR.glob("*.json")))
    raise TeachbotError(f"cannot find the task '{spec}': give a teachbot-task/1 file, a task of the "
                        f"knowledge base or one of: {known}.")
