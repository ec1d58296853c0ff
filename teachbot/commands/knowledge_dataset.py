"""`teachbot knowledge export-dataset TASK -o DIR`: the task's demonstrations as a LeRobotDataset v3.0
(teachbot.knowledge.lerobot)."""

from __future__ import annotations

import json
from pathlib import Path

from teachbot.errors import TeachbotError


def run(args) -> int:
    from teachbot.app import open_for_reading

    name = " ".join(args.name).strip()
    if not name or not args.output:
        raise TeachbotError("say which task and where: teachbot knowledge export-dataset TASK -o DIR")
    out = Path(args.output)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise TeachbotError(f"{out} is not an empty folder; choose a new one for the dataset (nothing was written).")
    from teachbot.execution.learned import RUN_RECORD
    from teachbot.knowledge.lerobot import write_dataset

    kb = open_for_reading(args.db)
    try:
        task = kb.find_task(name)
        if task is None:
            raise TeachbotError(f"there is no task called '{name}'. `teachbot knowledge tasks` lists them.")
        nodes = {n.id: n.name for n in task.root.walk()}
        episodes = [(nodes.get(node) if node is not None else None, record)
                    for node, record in kb.demonstration_entries(task.id)]
        episodes += [(None, record) for record in kb.records(task.id, RUN_RECORD)]  # the practice runs
        learned = kb.load_record(task.id, "learning_result")
    finally:
        kb.close()
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise TeachbotError("writing a LeRobot dataset needs pyarrow: pip install pyarrow") from None
    summary = write_dataset(out, name, episodes, learned)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {out}: a LeRobotDataset v3.0 of '{name}', {summary['episodes']} episodes, "
              f"{summary['frames']} frames at {summary['fps']} Hz.")
    return 0
