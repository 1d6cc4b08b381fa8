# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The SQLite mission store (pure: no ROS)."""

import math
import os
from pathlib import Path
import socket
import sqlite3
import subprocess
import sys
import textwrap

import pytest

from mission_common.mission import Coupling, TaskSpec
from mission_common.operator_state import Command
from mission_common.testing import child_env
from task_server.store import MissionStore, StoreError, task_from_json, task_to_json, TaskRecord

TASKS = [
    TaskSpec('a', 1.0, 2.0),
    TaskSpec('b', 3.0, 0.5, radius=0.2, dwell=1.5, window_open=2.0, window_close=20.0,
             priority=2.0, coupling=Coupling(forbidden=('robot1',),
                                             penalties=(('robot2', 0.5),),
                                             preferred=('robot3',), preference_cost=0.25,
                                             required_capability='camera')),
    TaskSpec('c', 0.0, 4.0, window_close=math.inf),
]


def test_task_json_round_trips():
    for task in TASKS:
        assert task_from_json(task_to_json(task)) == task


def test_in_memory_by_default():
    for path in ('', ':memory:'):
        with MissionStore(path) as store:
            assert store.path == ':memory:'
            assert store.start_time() is None
            assert store.add_tasks(enumerate(TASKS)) == [0, 1, 2]
            assert [r.spec for r in store.tasks()] == TASKS


def test_inserts_are_idempotent_by_index(tmp_path):
    with MissionStore(str(tmp_path / 'm.db')) as store:
        assert store.add_tasks(enumerate(TASKS)) == [0, 1, 2]
        assert store.add_tasks(enumerate(TASKS)) == []
        # A different task at a stored index does not replace the stored one.
        assert store.add_tasks([(0, TaskSpec('other', 9.0, 9.0)), (3, TASKS[0])], 'added') == [3]
        records = store.tasks()
    assert [r.index for r in records] == [0, 1, 2, 3]
    assert records[0].spec == TASKS[0]
    assert [r.source for r in records] == ['mission'] * 3 + ['added']


def test_resume_after_reopening_the_file(tmp_path):
    path = str(tmp_path / 'm.db')
    with MissionStore(path) as store:
        assert store.ensure_start_time(1000.5) == 1000.5
        store.add_tasks(enumerate(TASKS))
        store.update_progress([
            TaskRecord(0, TASKS[0], status=2, done=True, dwell_done=0.0, completed_at=3.25,
                       completed_by='robot2'),
            TaskRecord(1, TASKS[1], status=1, dwell_done=0.75, completed_at=math.nan),
        ])
    with MissionStore(path) as store:
        assert store.ensure_start_time(2000.0) == 1000.5  # the first start is kept
        assert store.add_tasks(enumerate(TASKS)) == []
        records = store.tasks()
    assert [r.spec for r in records] == TASKS
    assert [(r.status, r.done, r.dwell_done, r.completed_at, r.completed_by)
            for r in records] == [(2, True, 0.0, 3.25, 'robot2'), (1, False, 0.75, None, ''),
                                  (0, False, 0.0, None, '')]


def test_file_database_uses_wal(tmp_path):
    path = str(tmp_path / 'm.db')
    MissionStore(path).close()
    conn = sqlite3.connect(path)
    try:
        assert conn.execute('PRAGMA journal_mode').fetchone()[0] == 'wal'
    finally:
        conn.close()


def test_sigkill_loses_nothing(tmp_path):
    path = str(tmp_path / 'm.db')
    code = textwrap.dedent(f"""
        import os, signal
        from mission_common.mission import TaskSpec
        from task_server.store import MissionStore, TaskRecord
        store = MissionStore({path!r})
        store.ensure_start_time(5.0)
        store.add_tasks([(0, TaskSpec('a', 1.0, 1.0)), (1, TaskSpec('b', 2.0, 2.0))])
        store.update_progress([TaskRecord(1, None, status=2, done=True, completed_at=7.5,
                                          completed_by='robot1')])
        store.add_tasks([(2, TaskSpec('c', 3.0, 3.0))], 'added')
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, '-c', code], env=child_env(), timeout=60)
    assert proc.returncode == -9
    with MissionStore(path) as store:
        assert store.start_time() == 5.0
        records = store.tasks()
    assert [r.spec.name for r in records] == ['a', 'b', 'c']
    assert (records[1].done, records[1].completed_at, records[1].completed_by) == (
        True, 7.5, 'robot1')
    assert records[2].source == 'added'


def test_unusable_files_raise_store_error(tmp_path):
    garbage = tmp_path / 'garbage.db'
    garbage.write_bytes(b'this is not a database' * 100)
    with pytest.raises(StoreError, match='garbage.db'):
        MissionStore(str(garbage))
    with pytest.raises(StoreError, match='cannot open'):
        MissionStore(str(tmp_path / 'missing_dir' / 'm.db'))
    path = str(tmp_path / 'old.db')
    MissionStore(path).close()
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE meta SET value = '0' WHERE key = 'schema_version'")
    conn.close()
    with pytest.raises(StoreError, match='schema version'):
        MissionStore(path)


def test_a_second_holder_is_refused_with_the_first_named(tmp_path):
    path = str(tmp_path / 'm.db')
    first = MissionStore(path, holder='/task_server')
    try:
        with pytest.raises(StoreError) as refused:
            MissionStore(path, holder='/other_server')
        line = str(refused.value)
        assert '\n' not in line and line.startswith(f'{path}: in use by /task_server (pid ')
        assert f'pid {os.getpid()} on host {socket.gethostname()}' in line
        # A reader (a test, a tool) takes no lock.
        with MissionStore(path) as reader:
            assert reader.tasks() == []
    finally:
        first.close()
    MissionStore(path, holder='/other_server').close()   # released by close
    with MissionStore(path, holder='/a'), MissionStore(':memory:', holder='/b'):
        pass                                              # memory: nothing to lock


def test_the_lock_of_a_sigkilled_holder_is_released(tmp_path):
    path = str(tmp_path / 'm.db')
    code = textwrap.dedent(f"""
        import os, signal, sys
        from task_server.store import MissionStore
        store = MissionStore({path!r}, holder='/task_server')
        print('locked', flush=True)
        sys.stdin.readline()
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.Popen([sys.executable, '-c', code], env=child_env(),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'locked'
        with pytest.raises(StoreError, match=f'in use by /task_server \\(pid {proc.pid} '):
            MissionStore(path, holder='/task_server')
        proc.stdin.write('\n')
        proc.stdin.flush()
        assert proc.wait(timeout=60) == -9
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    with MissionStore(path, holder='/task_server') as store:
        assert store.tasks() == []


def test_an_empty_file_is_a_fresh_mission_and_says_so(tmp_path):
    empty = tmp_path / 'empty.db'
    empty.touch()
    with MissionStore(str(empty), holder='/task_server') as store:
        assert store.was_empty
        store.add_tasks(enumerate(TASKS))
    with MissionStore(str(empty)) as store:
        assert not store.was_empty and len(store.tasks()) == 3
    with MissionStore(str(tmp_path / 'new.db')) as store:
        assert not store.was_empty     # a file that did not exist is no surprise
    tableless = tmp_path / 'tableless.db'
    sqlite3.connect(tableless).execute('VACUUM')
    assert tableless.stat().st_size > 0
    with MissionStore(str(tableless)) as store:
        assert store.was_empty


def test_foreign_files_are_refused_and_left_untouched(tmp_path):
    text = tmp_path / 'notes.db'
    text.write_text('my notes, not a database\n')
    other = tmp_path / 'other.db'
    conn = sqlite3.connect(other)
    with conn:
        conn.execute('CREATE TABLE customers (name TEXT)')
        conn.execute("INSERT INTO customers VALUES ('ada')")
    conn.close()
    for path, why in [(text, 'not an SQLite database'),
                      (other, r'without the mission schema \(tables customers\)')]:
        before = path.read_bytes()
        for holder in ('', '/task_server'):
            with pytest.raises(StoreError, match=why) as refused:
                MissionStore(str(path), holder=holder)
            assert str(refused.value).startswith(f'{path}: ') and '\n' not in str(refused.value)
        assert path.read_bytes() == before
        assert not Path(f'{path}-wal').exists()
    conn = sqlite3.connect(other)
    assert conn.execute('PRAGMA journal_mode').fetchone()[0] == 'delete'   # not switched to WAL
    conn.close()
    MissionStore(str(text) + '.new', holder='/task_server').close()  # the lock was released


def test_a_database_from_before_the_operator_commands_is_resumed_and_extended(tmp_path):
    # The schema of the release before operator commands: meta and tasks only.
    path = tmp_path / 'old.db'
    with MissionStore(str(path)) as store:
        store.ensure_start_time(3.0)
        store.add_tasks(enumerate(TASKS))
    conn = sqlite3.connect(path)
    with conn:
        conn.execute('DROP TABLE operator_commands')
    conn.close()
    with MissionStore(str(path), holder='/task_server') as store:
        assert store.start_time() == 3.0 and len(store.tasks()) == 3
        assert store.commands() == []
        store.append_command(4.0, Command('cancel', task=1))
    with MissionStore(str(path)) as store:
        assert store.commands() == [(4.0, Command('cancel', task=1))]
    # A mission database with one of its tables missing is not that schema: refused.
    conn = sqlite3.connect(path)
    with conn:
        conn.execute('DROP TABLE tasks')
    conn.close()
    with pytest.raises(StoreError, match='without the mission schema'):
        MissionStore(str(path))
