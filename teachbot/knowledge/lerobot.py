"""A task's demonstrations as a LeRobotDataset v3.0 (the Hugging Face LeRobot format), written with pyarrow.

Layout (``codebase_version`` ``v3.0``, pinned as :data:`CODEBASE_VERSION`):

* ``meta/info.json`` — fps, totals, path templates, and the features below;
* ``meta/tasks.parquet`` — one row per task, indexed by the task's name, column ``task_index``;
* ``meta/episodes/chunk-000/file-000.parquet`` — one row per episode: ``episode_index``, ``tasks``
  (list of task names), ``length``, ``data/chunk_index``, ``data/file_index``,
  ``dataset_from_index``, ``dataset_to_index``, ``meta/episodes/chunk_index``,
  ``meta/episodes/file_index``;
* ``data/chunk-000/file-000.parquet`` — one row per recorded sample (frame) of every episode:
  ``observation.state`` (float32 × 8: the tool pose x, y, z in metres and its unit quaternion
  qx, qy, qz, qw, then the gripper, 0 open 1 closed), ``action`` (the same 8 values of the pose and
  gripper commanded for the next frame: the next recorded sample; the last frame repeats itself),
  ``timestamp`` (s from the episode's start), ``frame_index``, ``episode_index``, ``index``,
  ``task_index``, and LeRobot's two language columns: ``language_persistent`` (on every frame of
  an episode, the primitive subtasks it was segmented into, style ``subtask``, each with the time
  it begins) and ``language_events`` (on the frame nearest to it, each cue and command the teacher
  said while demonstrating, style ``interjection``, role ``user``).

An episode is a demonstration the knowledge base kept (a whole one, or a step-by-step one of one
subtask, which is then its only subtask) or a run of the learned task (practice, or performed on
request), after the demonstrations. The subtasks of a whole demonstration are the learned
assignment (the learning stage's ``learning_result``) when it was learned from that demonstration;
demonstrations it was not learned from carry none. A run carries the subtasks it performed, each
from the moment it began (its record's ``primitives``), and the teacher's spoken corrections as its
events. No video.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "crs_a465"
CHUNK = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK + ".parquet"
EPISODES_PATH = "meta/episodes/" + CHUNK + ".parquet"
STATE_NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper"]


def _language_types():
    import pyarrow as pa

    tool_calls = pa.list_(pa.string())
    persistent = pa.struct([pa.field("role", pa.string(), nullable=False), pa.field("content", pa.string()),
                            pa.field("style", pa.string()), pa.field("timestamp", pa.float32(), nullable=False),
                            pa.field("camera", pa.string()), pa.field("tool_calls", tool_calls)])
    event = pa.struct([pa.field("role", pa.string(), nullable=False), pa.field("content", pa.string()),
                       pa.field("style", pa.string()), pa.field("camera", pa.string()),
                       pa.field("tool_calls", tool_calls)])
    return pa.list_(persistent), pa.list_(event)


def features() -> dict:
    vector = {"dtype": "float32", "shape": [len(STATE_NAMES)], "names": list(STATE_NAMES)}
    scalar = {"shape": [1], "names": None}
    return {"observation.state": dict(vector), "action": dict(vector),
            "timestamp": {"dtype": "float32", **scalar}, "frame_index": {"dtype": "int64", **scalar},
            "episode_index": {"dtype": "int64", **scalar}, "index": {"dtype": "int64", **scalar},
            "task_index": {"dtype": "int64", **scalar},
            "language_persistent": {"dtype": "language", **scalar}, "language_events": {"dtype": "language", **scalar}}


def _subtasks(record: dict, node_name: str | None, learned: dict | None) -> list[tuple[str, float]]:
    """(primitive name, start time from the episode's start) of the episode."""
    t = record["samples"]["t"]
    if node_name is not None:
        return [(node_name, 0.0)]
    if "primitives" in record:  # a run of the learned task: what it performed, from when
        return [(str(p["name"]), float(p["t"]) - float(t[0])) for p in record["primitives"]]
    spans = (learned or {}).get("assignment") or []
    if not spans or abs(float(spans[-1]["end"]) - float(t[-1])) > 1e-6 or abs(float(spans[0]["start"]) - float(t[0])) > 1e-6:
        return []  # learned from another demonstration (or not learned): no subtask annotation
    return [(str(s["primitive"]), float(s["start"]) - float(t[0])) for s in spans]


def write_dataset(folder: Path, task_name: str, episodes: list[tuple[str | None, dict]], learned: dict | None) -> dict:
    """Write the dataset of ``episodes`` ((subtask name or None, teachbot-demonstration/1 record), in
    order) into ``folder``; returns a summary. The episodes must share one sampling rate."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from teachbot.knowledge.errors import KnowledgeBaseError

    if not episodes:
        raise KnowledgeBaseError(f"'{task_name}' has no kept demonstrations to export.")
    rates = {float(rec.get("rate_hz", 0)) for _, rec in episodes}
    if len(rates) != 1 or min(rates) <= 0:
        raise KnowledgeBaseError(f"the demonstrations of '{task_name}' have different sampling rates "
                                 f"({sorted(rates)} Hz); a dataset has one.")
    fps = rates.pop()
    fps = int(fps) if fps.is_integer() else fps
    persistent_type, event_type = _language_types()
    columns: dict[str, list] = {k: [] for k in ("observation.state", "action", "timestamp", "frame_index",
                                                "episode_index", "index", "task_index", "language_persistent",
                                                "language_events")}
    episode_rows = []
    index = 0
    for e, (node_name, record) in enumerate(episodes):
        samples = record["samples"]
        t = np.asarray(samples["t"], dtype=float)
        state = np.column_stack([np.asarray(samples["pose"], dtype=float),
                                 np.asarray(samples["gripper"], dtype=float)]).astype(np.float32)  # (n, 8)
        action = np.vstack([state[1:], state[-1:]])
        n = len(t)
        subtasks = [{"role": "assistant", "content": name, "style": "subtask", "timestamp": np.float32(start),
                     "camera": None, "tool_calls": None} for name, start in _subtasks(record, node_name, learned)]
        events: list[list[dict]] = [[] for _ in range(n)]
        for ev in record.get("events", []):
            if ev.get("text"):
                frame = int(np.argmin(np.abs(t - float(ev["t"]))))
                events[frame].append({"role": "user", "content": str(ev["text"]), "style": "interjection",
                                      "camera": None, "tool_calls": None})
        columns["observation.state"].extend(state.tolist())
        columns["action"].extend(action.tolist())
        columns["timestamp"].extend((t - t[0]).astype(np.float32).tolist())
        columns["frame_index"].extend(range(n))
        columns["episode_index"].extend([e] * n)
        columns["index"].extend(range(index, index + n))
        columns["task_index"].extend([0] * n)
        columns["language_persistent"].extend([subtasks] * n)
        columns["language_events"].extend(events)
        episode_rows.append({"episode_index": e, "tasks": [task_name], "length": n, "data/chunk_index": 0,
                             "data/file_index": 0, "dataset_from_index": index, "dataset_to_index": index + n,
                             "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
        index += n
    vector = pa.list_(pa.float32(), len(STATE_NAMES))
    schema = pa.schema([("observation.state", vector), ("action", vector), ("timestamp", pa.float32()),
                        ("frame_index", pa.int64()), ("episode_index", pa.int64()), ("index", pa.int64()),
                        ("task_index", pa.int64()), ("language_persistent", persistent_type),
                        ("language_events", event_type)])
    folder = Path(folder)
    data_path = folder / DATA_PATH.format(chunk_index=0, file_index=0)
    data_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(columns, schema=schema), data_path)
    episodes_path = folder / EPISODES_PATH.format(chunk_index=0, file_index=0)
    episodes_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episode_rows), episodes_path)
    tasks = pa.table({"task_index": pa.array([0], pa.int64()), "task": pa.array([task_name])})
    # as pandas' DataFrame.to_parquet writes one indexed by the task (how LeRobot reads it back)
    tasks = tasks.replace_schema_metadata({b"pandas": json.dumps({
        "index_columns": ["task"], "column_indexes": [], "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
             "metadata": None},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object",
             "metadata": None}], "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.0.0"}).encode()})
    pq.write_table(tasks, folder / "meta" / "tasks.parquet")
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": len(episodes),
            "total_frames": index, "total_tasks": 1, "chunks_size": 1000, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "fps": fps, "splits": {"train": f"0:{len(episodes)}"},
            "data_path": DATA_PATH, "video_path": None, "features": features()}
    (folder / "meta" / "info.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return {"episodes": len(episodes), "frames": index, "fps": fps, "folder": str(folder)}
