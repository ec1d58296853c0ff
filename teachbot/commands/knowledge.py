"""`teachbot knowledge objects|tasks|task NAME [--json]`: inspect the knowledge base."""

from __future__ import annotations

import json
import sys

from teachbot.errors import TeachbotError


def run(args) -> int:
    from rich.console import Console
    from rich.table import Table

    if args.what in ("export", "import", "export-dataset"):
        from teachbot.commands import knowledge_transfer

        return knowledge_transfer.run(args)
    from teachbot.app import open_for_reading

    kb = open_for_reading(args.db)
    try:
        if args.what == "objects":
            objects = kb.objects()
            if args.json:
                print(json.dumps({"objects": [{"name": o.name, "color": o.color, "roles": o.roles,
                                               "places": o.places, "identifiable": o.identifiable,
                                               "docking_poses": len(o.docking_poses),
                                               "grasping_poses": len(o.grasping_poses)} for o in objects]}))
            else:
                table = Table("name", "identifiable", "colour", "functional roles", "typical places")
                for o in objects:
                    table.add_row(o.name, "yes" if o.identifiable else "name only", o.color or "",
                                  o.roles or "", ", ".join(o.places))
                Console().print(table)
        elif args.what == "tasks":
            tasks = kb.tasks()
            if args.json:
                print(json.dumps({"tasks": [{"name": t.name, "learned": t.learned,
                                             "steps": len(t.root.children)} for t in tasks]}))
            else:
                table = Table("task", "learned", "steps")
                for t in tasks:
                    table.add_row(t.name, "yes" if t.learned else "not yet", str(len(t.root.children)))
                Console().print(table)
        elif args.what == "demonstration":
            name = " ".join(args.name).strip()
            task = kb.find_task(name) if name else None
            if task is None:
                raise TeachbotError(f"there is no task called '{name}'. `teachbot knowledge tasks` lists them.")
            whole = [rec for node, rec in kb.demonstration_entries(task.id) if node is None]
            if not whole:
                raise TeachbotError(f"'{name}' has no kept demonstration yet.")
            text = json.dumps(whole[-1])
            if args.output:
                from pathlib import Path

                Path(args.output).write_text(text + "\n", encoding="utf-8")
                print(f"wrote {args.output}", file=sys.stderr)
            else:
                print(text)
        else:
            name = " ".join(args.name).strip()
            if not name:
                raise TeachbotError("say which task: teachbot knowledge task NAME")
            task = kb.find_task(name)
            if task is None:
                raise TeachbotError(f"there is no task called '{name}'. `teachbot knowledge tasks` lists them.")
            if args.json:
                structure = {"format": "teachbot-task/1", **task.root.to_structure(with_slots=True),
                             "learned": task.learned}
                print(json.dumps(structure))
            else:
                from teachbot.dialogue.tree_view import task_tree

                Console().print(task_tree(task.root))
    finally:
        kb.close()
    return 0
