# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""SQLite persistence of a mission: tasks, their progress and the mission start time.

Pure (standard library ``sqlite3`` + the mission model, no rclpy). The task server writes every
change as its own committed transaction, in WAL mode, so a process killed with SIGKILL loses
nothing that was published. Tasks are keyed by their index: inserting a mission's tasks again
(a restart on the same database) is a no-op, so nothing is ever duplicated and the stored
progress wins over the mission file.

A path of ``''`` or ``':memory:'`` keeps the database in memory (nothing survives the process).
"""

from dataclasses import dataclass
import json
import math
import sqlite3

from mission_common.mission import (
    AgentSpec,
    Mission,
    mission_from_dict,
    mission_to_dict,
    MissionError,
    TaskSpec,
)

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS tasks (
    idx INTEGER PRIMARY KEY,            -- task index = array index on tasks/poses
    name TEXT NOT NULL,
    x REAL NOT NULL,
    y REAL NOT NULL,
    spec TEXT NOT NULL,                 -- JSON: the task in the mission-file layout
    source TEXT NOT NULL,               -- 'mission' or 'added' (tasks/add at runtime)
    status INTEGER NOT NULL DEFAULT 0,  -- 0 open, 1 in progress, 2 done
    done INTEGER NOT NULL DEFAULT 0,
    dwell_done REAL NOT NULL DEFAULT 0,
    completed_at REAL,                  -- seconds since mission start
    completed_by TEXT                   -- name of the agent that completed it
);
"""


class StoreError(RuntimeError):
    """A database that cannot be opened or used, with the path and the reason."""


@dataclass(frozen=True)
class TaskRecord:
    """One stored task with its progress."""

    index: int
    spec: TaskSpec
    source: str = 'mission'
    status: int = 0
    done: bool = False
    dwell_done: float = 0.0
    completed_at: float | None = None
    completed_by: str = ''


def task_to_json(task: TaskSpec) -> str:
    """Serialise a task as JSON in the mission-file layout (like ``mission_to_dict``)."""
    data = mission_to_dict(Mission((AgentSpec('_'),), (task,)))['tasks'][0]
    return json.dumps(data, sort_keys=True)


def task_from_json(text: str) -> TaskSpec:
    return mission_from_dict({'agents': [{'name': '_'}], 'tasks': [json.loads(text)]}).tasks[0]


class MissionStore:
    """The mission database. Every method commits before it returns."""

    def __init__(self, path: str = ''):
        self.path = path or ':memory:'
        try:
            self._conn = sqlite3.connect(self.path, timeout=1.0, check_same_thread=False)
            if self.path != ':memory:':
                self._conn.execute('PRAGMA journal_mode=WAL')
                # In WAL mode NORMAL loses nothing on a process crash (only on power loss).
                self._conn.execute('PRAGMA synchronous=NORMAL')
            with self._conn:
                self._conn.executescript(_SCHEMA)
                self._conn.execute('INSERT OR IGNORE INTO meta VALUES (?, ?)',
                                   ('schema_version', str(SCHEMA_VERSION)))
            version = self._meta('schema_version')
        except sqlite3.Error as exc:
            raise StoreError(f'{self.path}: cannot open mission database: {exc}') from exc
        if version != str(SCHEMA_VERSION):
            self.close()
            raise StoreError(f'{self.path}: schema version {version}, expected {SCHEMA_VERSION}')

    def close(self) -> None:
        conn, self._conn = getattr(self, '_conn', None), None
        if conn is not None:
            conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _meta(self, key):
        row = self._conn.execute('SELECT value FROM meta WHERE key = ?', (key,)).fetchone()
        return None if row is None else row[0]

    def start_time(self) -> float | None:
        """Mission start (seconds of the node clock), or None before the first start."""
        value = self._meta('mission_start')
        return None if value is None else float(value)

    def ensure_start_time(self, now: float) -> float:
        """Store ``now`` as the mission start unless one is stored; return the stored one."""
        with self._conn:
            self._conn.execute('INSERT OR IGNORE INTO meta VALUES (?, ?)',
                               ('mission_start', repr(float(now))))
        return self.start_time()

    def add_tasks(self, tasks, source: str = 'mission') -> list[int]:
        """Insert ``(index, TaskSpec)`` pairs whose index is not stored yet (idempotent).

        :returns: the indices actually inserted.
        """
        inserted = []
        with self._conn:
            for index, task in tasks:
                cur = self._conn.execute(
                    'INSERT OR IGNORE INTO tasks (idx, name, x, y, spec, source) '
                    'VALUES (?, ?, ?, ?, ?, ?)',
                    (int(index), task.name, task.x, task.y, task_to_json(task), source))
                if cur.rowcount:
                    inserted.append(int(index))
        return inserted

    def update_progress(self, records) -> None:
        """Write the progress fields of ``records`` (``TaskRecord``) in one transaction."""
        with self._conn:
            self._conn.executemany(
                'UPDATE tasks SET status = ?, done = ?, dwell_done = ?, completed_at = ?, '
                'completed_by = ? WHERE idx = ?',
                [(int(r.status), int(bool(r.done)), float(r.dwell_done),
                  None if r.completed_at is None or math.isnan(r.completed_at)
                  else float(r.completed_at), r.completed_by or None, int(r.index))
                 for r in records])

    def tasks(self) -> list[TaskRecord]:
        """Every stored task, by index."""
        rows = self._conn.execute(
            'SELECT idx, spec, source, status, done, dwell_done, completed_at, completed_by '
            'FROM tasks ORDER BY idx').fetchall()
        out = []
        for idx, spec, source, status, done, dwell, at, by in rows:
            try:
                task = task_from_json(spec)
            except (MissionError, ValueError) as exc:
                raise StoreError(f'{self.path}: task {idx} is corrupt: {exc}') from exc
            out.append(TaskRecord(idx, task, source, int(status), bool(done), float(dwell),
                                  None if at is None else float(at), by or ''))
        return out
