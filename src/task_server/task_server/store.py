# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""SQLite persistence of a mission: tasks, their progress, operator commands, the start time.

Pure (standard library ``sqlite3`` + the mission model, no rclpy). The task server writes every
change as its own committed transaction, in WAL mode, so a process killed with SIGKILL loses
nothing that was published. Tasks are keyed by their index: inserting a mission's tasks again
(a restart on the same database) is a no-op, so nothing is ever duplicated and the stored
progress wins over the mission file. Every accepted operator command is appended to
``operator_commands`` with its mission time (:meth:`MissionStore.append_command`), in the same
transaction as the task records it changed; a restarted server replays them in order. The
server compacts the log to the commands that still stand (:meth:`MissionStore.replace_commands`),
so it stays as small as the operator state.

A path of ``''`` or ``':memory:'`` keeps the database in memory (nothing survives the process).

**One server per database.** A store opened with a ``holder`` (the task server's node name)
takes an exclusive ``flock`` on the side file ``<database>.lock`` and writes the holder (node,
pid, host) into it; a second holder is refused with a :class:`StoreError` naming the first. The
kernel drops the lock when the holding process ends in any way, SIGKILL included, so a restarted
server always gets it. A store opened without a holder (tests, tools reading a mission) takes no
lock. The lock is per machine: the database must be on a local file system, as SQLite's WAL
mode requires anyway.

**Files that are not a mission database.** A 0-byte file (``touch mission.db``, or a copy that
was cut short) is a fresh mission, and :attr:`MissionStore.was_empty` tells the node to say so
with a WARN line; so is an SQLite file without any table. Anything else that is not this
schema, whether not SQLite at all or an SQLite database with other tables, is refused with a
:class:`StoreError` before anything is written to it: a foreign file is never overwritten. A
mission database written before the operator commands existed (tables ``meta`` and ``tasks``
only) is this schema too: the ``operator_commands`` table is added to it.
"""

from dataclasses import dataclass
import fcntl
import json
import math
import os
from pathlib import Path
import socket
import sqlite3
import time

from mission_common.mission import (
    AgentSpec,
    Mission,
    mission_from_dict,
    mission_to_dict,
    MissionError,
    TaskSpec,
)
from mission_common.operator_state import Command

SCHEMA_VERSION = 1
#: The side file of a database's exclusive lock (it holds the holder's description).
LOCK_SUFFIX = '.lock'
#: The first 16 bytes of every SQLite 3 database file.
SQLITE_HEADER = b'SQLite format 3\x00'
#: The tables of a mission database.
TABLES = frozenset({'meta', 'tasks', 'operator_commands'})
#: The tables of a mission database of an earlier release (the missing ones are created).
EARLIER_TABLES = (frozenset({'meta', 'tasks'}),)

# One transaction: a crash during the very first start leaves no half-made schema.
_SCHEMA = """
BEGIN;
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
    status INTEGER NOT NULL DEFAULT 0,  -- 0 open, 1 in progress, 2 done, 3 cancelled
    done INTEGER NOT NULL DEFAULT 0,
    dwell_done REAL NOT NULL DEFAULT 0,
    completed_at REAL,                  -- seconds since mission start
    completed_by TEXT                   -- name of the agent that completed it
);
CREATE TABLE IF NOT EXISTS operator_commands (
    seq INTEGER PRIMARY KEY,            -- the order in which they were accepted
    at REAL NOT NULL,                   -- seconds since mission start
    command TEXT NOT NULL               -- JSON: kind, agent, task, value (Command.to_dict)
);
INSERT OR IGNORE INTO meta VALUES ('schema_version', '%d');
COMMIT;
""" % SCHEMA_VERSION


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


def holder_line(holder: str) -> str:
    """Describe who holds a database: ``holder`` (a node name), pid, host and since when."""
    return (f'{holder} (pid {os.getpid()} on host {socket.gethostname()}, since '
            f'{time.strftime("%Y-%m-%d %H:%M:%S")})')


class MissionStore:
    """The mission database. Every method commits before it returns.

    :param path: the SQLite file; ``''`` or ``':memory:'`` for memory.
    :param holder: who uses it (e.g. the task server's node name): take the exclusive lock
        (module docstring) until :meth:`close`. ``''``: no lock.
    :raises StoreError: the database is locked by another holder, cannot be opened, is a
        foreign file or has another schema version.
    :ivar was_empty: the file existed but held no mission (0 bytes or no table): a fresh one.
    """

    def __init__(self, path: str = '', *, holder: str = ''):
        self.path = path or ':memory:'
        self.was_empty = False
        self._conn = None
        self._lock_fd = None
        try:
            if holder and self.path != ':memory:':
                self._lock(holder)
            self._open()
        except BaseException:
            self.close()
            raise

    def _lock(self, holder: str) -> None:
        lock_path = self.path + LOCK_SUFFIX
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise StoreError(f'{self.path}: cannot open lock file {lock_path}: '
                             f'{exc.strerror}') from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if not isinstance(exc, BlockingIOError):
                os.close(fd)
                raise StoreError(f'{self.path}: cannot lock {lock_path}: {exc.strerror}'
                                 ) from exc
            held_by = os.pread(fd, 1000, 0).decode(errors='replace').strip()
            os.close(fd)
            raise StoreError(f'{self.path}: in use by {held_by or "another process"} (lock file '
                             f'{lock_path}); stop it first or give this server another database'
                             ) from None
        self._lock_fd = fd
        os.ftruncate(fd, 0)
        os.pwrite(fd, (holder_line(holder) + '\n').encode(), 0)

    def _check_file(self) -> None:
        """Set :attr:`was_empty` for a 0-byte file; refuse a file that is not SQLite."""
        path = Path(self.path)
        try:
            if not path.exists() or path.is_dir():
                return              # SQLite creates it (a directory fails to open)
            if path.stat().st_size == 0:
                wal = Path(self.path + '-wal')
                # SQLite rebuilds a database from a non-empty WAL: not empty then.
                self.was_empty = not wal.exists() or wal.stat().st_size == 0
                return
            with path.open('rb') as f:
                head = f.read(len(SQLITE_HEADER))
        except OSError as exc:
            raise StoreError(f'{self.path}: cannot open mission database: {exc}') from exc
        if head != SQLITE_HEADER:
            raise StoreError(f'{self.path}: not an SQLite database (a foreign file): refusing '
                             f'to use it, it is left untouched')

    def _open(self) -> None:
        memory = self.path == ':memory:'
        if not memory:
            self._check_file()
        try:
            self._conn = sqlite3.connect(self.path, timeout=1.0, check_same_thread=False)
            # Before anything writes (even the journal mode): a foreign database stays as it is.
            tables = {name for (name,) in self._conn.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            if tables and tables != TABLES and tables not in EARLIER_TABLES:
                raise StoreError(
                    f'{self.path}: an SQLite database without the mission schema (tables '
                    f'{", ".join(sorted(tables))}): refusing to use it, it is left untouched')
            self.was_empty = self.was_empty or (not tables and not memory
                                                and Path(self.path).stat().st_size > 0)
            if not memory:
                self._conn.execute('PRAGMA journal_mode=WAL')
                # In WAL mode NORMAL loses nothing on a process crash (only on power loss).
                self._conn.execute('PRAGMA synchronous=NORMAL')
            self._conn.executescript(_SCHEMA)
            version = self._meta('schema_version')
        except sqlite3.Error as exc:
            raise StoreError(f'{self.path}: cannot open mission database: {exc}') from exc
        if version != str(SCHEMA_VERSION):
            raise StoreError(f'{self.path}: schema version {version}, expected {SCHEMA_VERSION}')

    def close(self) -> None:
        """Close the database and release the lock (if held)."""
        conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()
        fd, self._lock_fd = self._lock_fd, None
        if fd is not None:
            os.close(fd)    # releases the flock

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
            self._write_progress(records)

    def _write_progress(self, records) -> None:
        self._conn.executemany(
            'UPDATE tasks SET status = ?, done = ?, dwell_done = ?, completed_at = ?, '
            'completed_by = ? WHERE idx = ?',
            [(int(r.status), int(bool(r.done)), float(r.dwell_done),
              None if r.completed_at is None or math.isnan(r.completed_at)
              else float(r.completed_at), r.completed_by or None, int(r.index))
             for r in records])

    def append_command(self, at: float, command: Command, records=()) -> None:
        """Append an accepted operator command and the records it changed, in one transaction.

        :param at: mission time (seconds since the mission start).
        :param records: the ``TaskRecord`` the command changed (a cancelled task's status).
        """
        with self._conn:
            self._conn.execute('INSERT INTO operator_commands (at, command) VALUES (?, ?)',
                               (float(at), json.dumps(command.to_dict(), sort_keys=True)))
            self._write_progress(records)

    def replace_commands(self, entries) -> None:
        """Replace the whole operator log by ``entries`` (``(mission time, Command)``), at once.

        The compaction of the log (the task server keeps only the commands that still stand,
        :func:`~mission_common.operator_state.essential_commands`): one transaction, so a
        crash leaves the old log or the new one.
        """
        with self._conn:
            self._conn.execute('DELETE FROM operator_commands')
            self._conn.executemany(
                'INSERT INTO operator_commands (at, command) VALUES (?, ?)',
                [(float(at), json.dumps(cmd.to_dict(), sort_keys=True)) for at, cmd in entries])

    def command_count(self) -> int:
        """Return how many operator commands the log holds."""
        return self._conn.execute('SELECT COUNT(*) FROM operator_commands').fetchone()[0]

    def commands(self) -> list[tuple[float, Command]]:
        """Every stored operator command, ``(mission time, Command)`` in the order accepted."""
        out, parsed = [], {}
        for seq, at, text in self._conn.execute(
                'SELECT seq, at, command FROM operator_commands ORDER BY seq'):
            cmd = parsed.get(text)
            if cmd is None:
                # Commands are frozen: a log that repeats one (a flood) parses it once.
                try:
                    cmd = parsed[text] = Command.from_dict(json.loads(text))
                except (TypeError, ValueError) as exc:
                    raise StoreError(f'{self.path}: operator command {seq} is corrupt: {exc}'
                                     ) from exc
            out.append((float(at), cmd))
        return out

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
