# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The mission-planner CLI: help, train, evaluate, table3 (shipped), errors."""

import json

import numpy as np
import pytest

from mission_planner.cli.commands import _train_many, main
from mission_planner.cli.operator import WORDS as OPERATOR_WORDS
from mission_planner.experiments.evaluation import PolicyResult  # noqa: F401  (import check)
from mission_planner.learning.qlearning import recipe

TABLE3_KEYS = {'agents', 'tasks', 'encoding', 'states', 'actions', 'train_steps',
               'train_seconds', 'learned_steps', 'greedy_steps', 'optimal_steps',
               'learned_ci95', 'greedy_ci95', 'livelocks'}


def test_help_exits_zero(capsys):
    with pytest.raises(SystemExit) as info:
        main(['--help'])
    assert info.value.code == 0
    assert 'table3' in capsys.readouterr().out
    for command in ('train', 'evaluate', 'table3', 'ship'):
        with pytest.raises(SystemExit) as info:
            main([command, '--help'])
        assert info.value.code == 0


def test_the_op_summary_names_every_operator_command(capsys):
    """``mission-planner --help`` lists every word ``mission-planner op`` takes."""
    with pytest.raises(SystemExit):
        main(['--help'])
    out = ' '.join(capsys.readouterr().out.split())
    summary = out.split(' op ', 1)[1].split('options:')[0]
    assert [w for w in OPERATOR_WORDS if w not in summary] == [], summary


def test_train_then_evaluate(tmp_path, capsys):
    out = tmp_path / 'p.npz'
    assert main(['train', '--agents', '2', '--tasks', '2', '--steps', '50000', '--encoding',
                 'order', '--seed', '1', '--out', str(out), '--quiet',
                 '--plots', str(tmp_path / 'plots')]) == 0
    assert out.is_file() and (tmp_path / 'plots' / 'bellman.png').is_file()
    report = tmp_path / 'eval.json'
    assert main(['evaluate', '--policy', str(out), '--episodes', '50', '--seed', '2',
                 '--json', str(report), '--quiet']) == 0
    rows = json.loads(report.read_text())['rows']
    assert len(rows) == 1 and TABLE3_KEYS <= set(rows[0])
    assert rows[0]['train_steps'] == 50_000 and rows[0]['encoding'] == 'order'
    assert 'learned' in capsys.readouterr().out


def test_evaluate_reports_a_bad_file_in_one_line(tmp_path, capsys):
    missing = tmp_path / 'missing.npz'
    assert main(['evaluate', '--policy', str(missing), '--quiet']) == 1
    err = capsys.readouterr().err.strip()
    assert err == f'error: {missing}: no such policy file'


def test_table3_with_shipped_policies(tmp_path):
    report = tmp_path / 't3.json'
    assert main(['table3', '--shipped', '--episodes', '30', '--seed', '0', '--json',
                 str(report), '--plots', str(tmp_path / 'plots'), '--quiet']) == 0
    data = json.loads(report.read_text())
    rows = data['rows']
    assert {(r['tasks'], r['encoding']) for r in rows} == {
        (m, e) for m in (1, 2, 3, 4) for e in ('paper', 'order')}
    for row in rows:
        assert TABLE3_KEYS <= set(row) and row['agents'] == 2 and row['train_steps'] > 0
    assert len(data['robustness']) == len(rows)
    for name in ('fig3a_trajectories', 'fig3b_bellman_error', 'fig3c_learning_curve',
                 'fig4_steps_by_tasks'):
        assert (tmp_path / 'plots' / f'{name}.png').stat().st_size > 1000


def test_training_in_processes_gives_the_same_tables():
    cfgs = [recipe('order', 2, 2, seed=1, total_steps=40_000),
            recipe('paper', 2, 3, seed=2, total_steps=60_000)]
    alone, pooled = _train_many(cfgs, True, 1), _train_many(cfgs, True, 2)
    for a, b in zip(alone, pooled):
        assert a.config == b.config
        np.testing.assert_array_equal(a.table.q[:a.table.size], b.table.q[:b.table.size])
        np.testing.assert_array_equal(a.table.state_keys(), b.table.state_keys())
