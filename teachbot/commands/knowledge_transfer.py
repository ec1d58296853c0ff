"""`teachbot knowledge export TASK -o FILE` and `teachbot knowledge import FILE [--replace]`:
a task with everything it needs as one ``teachbot-task-bundle/1`` file (teachbot.knowledge.bundle)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from teachbot.errors import TeachbotError


def run(args) -> int:
    from teachbot.app import open_knowledge_base

    if args.what == "export":
        return _export(args)
    if args.what == "export-dataset":
        from teachbot.commands import knowledge_dataset

        return knowledge_dataset.run(args)
    return _import(args, open_knowledge_base)


def _task_name(args) -> str:
    name = " ".join(args.name).strip()
    if not name:
        raise TeachbotError(f"say which task: teachbot knowledge {args.what} TASK -o ...")
    return name


def _export(args) -> int:
    from teachbot import __version__
    from teachbot.knowledge.bundle import export_task

    name = _task_name(args)
    if not args.output:
        raise TeachbotError("say where to write the bundle: teachbot knowledge export TASK -o FILE")
    from teachbot.app import open_for_reading

    kb = open_for_reading(args.db)
    try:
        task = kb.find_task(name)
        if task is None:
            raise TeachbotError(f"there is no task called '{name}'. `teachbot knowledge tasks` lists them.")
        bundle = export_task(kb, task.id, version=__version__)
    finally:
        kb.close()
    try:
        Path(args.output).write_text(json.dumps(bundle) + "\n", encoding="utf-8")
    except OSError as exc:
        raise TeachbotError(f"cannot write {args.output}: {exc.strerror}.") from None
    summary = {"wrote": args.output, "task": name, "nodes": _count(bundle["task"]["root"]),
               "objects": len(bundle["objects"]), "words": len(bundle["words"]),
               "artefacts": len(bundle["artefacts"]), "demonstrations": len(bundle["demonstrations"])}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {args.output}: '{name}' with {summary['nodes']} nodes, {summary['objects']} objects, "
              f"{summary['words']} learned words, {summary['artefacts']} learned artefacts and "
              f"{summary['demonstrations']} demonstrations.")
    return 0


def _count(node: dict) -> int:
    return 1 + sum(_count(c) for c in node.get("children", []))


def _import(args, open_knowledge_base) -> int:
    from teachbot.jsonfile import read_json_file
    from teachbot.knowledge.bundle import check_bundle, import_bundle, plan_import

    if len(args.name) != 1:
        raise TeachbotError("say which bundle: teachbot knowledge import FILE")
    path = Path(args.name[0])
    bundle = check_bundle(read_json_file(path, "task bundle"), str(path))
    kb = open_knowledge_base(args.db)
    try:
        plan = plan_import(kb, bundle)
        replace = bool(args.replace)
        if plan.replaces_anything and not replace:
            if not sys.stdin.isatty():
                raise TeachbotError(f"importing {path} would replace {plan.describe()}; nothing was changed. "
                                    "Run it again with --replace to replace it.")
            answer = input(f"Importing {path} replaces {plan.describe()}. Replace it? (yes/no) ").strip().lower()
            if answer not in ("y", "yes"):
                print("Nothing was changed.")
                return 1
            replace = True
        task_id = import_bundle(kb, bundle, replace=replace)
        learned = kb.task(task_id).learned
    finally:
        kb.close()
    result = {"imported": plan.task_name, "task_id": task_id, "replaced_task": plan.replaces_task is not None,
              "new_objects": plan.new_objects, "changed_objects": plan.changed_objects, "learned": learned}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"imported '{plan.task_name}'" + (" (replacing the one that was here)" if result["replaced_task"] else "")
              + (f"; new objects: {', '.join(plan.new_objects)}" if plan.new_objects else "")
              + ("; it is learned and can be performed." if learned else "."))
    return 0
