# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The scale benchmark: paired with the evaluation's episodes, its report, the CLI's files."""

import json

import numpy as np
import pytest

from mission_planner.cli.commands import main
from mission_planner.experiments.evaluation import run_sequential
from mission_planner.experiments.scale import cell_report, CellRun, run_cell, run_grid, ScaleConfig
from mission_planner.experiments.scale_report import (
    heatmap_norm,
    heatmap_values,
    ortools_table,
    summary_table,
)
from mission_planner.peers.registry import make_peer, PEER_NAMES

CELL_KEYS = {'agents', 'tasks', 'best_peer', 'policies'}
ROW_KEYS = {'episodes', 'mean', 'ci95', 'livelocks', 'decision_ms_p50', 'decision_ms_p99',
            'minus_greedy', 'minus_greedy_ci95', 'minus_best_peer', 'minus_best_peer_ci95',
            'vs_greedy', 'dual_allocations'}


def test_cells_run_the_evaluations_paired_episodes():
    # Same seed, same missions and wander stream as evaluation.run_sequential.
    for name in ('greedy', 'hungarian'):
        cell = run_cell(name, 3, 4, 25, 6, max_steps=100)
        reference = run_sequential(make_peer(name), 3, 4, 25, 6, max_steps=100)
        np.testing.assert_array_equal(cell.steps, reference.steps)
        assert cell.decision_seconds.size == cell.steps.sum()


def test_cell_report_compares_with_greedy_the_best_peer_and_the_optimum():
    runs = {p: run_cell(p, 2, 4, 30, 2) for p in ('greedy', 'hungarian', 'auction')}
    runs['optimal'] = run_cell('optimal', 2, 4, 10, 2)
    cell = cell_report(runs)
    assert CELL_KEYS <= set(cell) and cell['best_peer'] == 'auction'
    for name in ('greedy', 'hungarian', 'auction'):
        row = cell['policies'][name]
        assert ROW_KEYS <= set(row)
        assert row['gap_to_optimal'] >= 0.0
    assert cell['policies']['greedy']['minus_greedy'] == 0.0
    assert cell['policies']['auction']['minus_best_peer'] == 0.0
    assert cell['policies']['greedy']['minus_best_peer'] > 0
    assert cell['optimal']['episodes'] == 10


def test_grid_is_the_same_in_processes():
    config = ScaleConfig(agents=(2, 3), tasks=(3,), episodes=8, seed=4,
                         policies=('greedy', 'auction'))
    one, two = run_grid(config, jobs=1), run_grid(config, jobs=2)
    assert [c['policies']['auction']['mean'] for c in one['cells']] == \
        [c['policies']['auction']['mean'] for c in two['cells']]
    assert one['policies'] == ['greedy', 'auction', 'optimal']


def test_scale_cli_writes_the_json_and_the_heatmap(tmp_path, capsys):
    report = tmp_path / 'scale.json'
    assert main(['scale', '--agents', '2,3', '--tasks', '2,5', '--episodes', '12', '--seed',
                 '3', '--json', str(report), '--plots', str(tmp_path / 'plots'), '--quiet',
                 '--jobs', '1']) == 0
    assert (tmp_path / 'plots' / 'scale_heatmap.png').stat().st_size > 1000
    data = json.loads(report.read_text())
    assert {'seed', 'episodes', 'max_steps', 'agents', 'tasks', 'policies', 'cells',
            'wall_seconds', 'optimal_episodes'} <= set(data)
    assert data['policies'] == ['greedy', 'hungarian', 'auction', 'auction_ls', 'fleet',
                                'optimal']
    assert [(c['agents'], c['tasks']) for c in data['cells']] == [(2, 2), (2, 5), (3, 2),
                                                                  (3, 5)]
    for cell in data['cells']:
        assert CELL_KEYS <= set(cell) and 'optimal' in cell
        for name in ('greedy', 'hungarian', 'auction', 'auction_ls', 'fleet'):
            assert ROW_KEYS <= set(cell['policies'][name])
            assert cell['policies'][name]['livelocks'] == 0
    ratio, num, den = heatmap_values(data)
    # The learned fleet layer against the best peer: never above it by more than noise.
    assert (num, den) == ('best learned', 'best peer') and (ratio <= 1.05).all()
    out = capsys.readouterr().out
    assert summary_table(data).splitlines()[0] in out and 'auction_ls' in out


def test_scale_cli_rejects_an_unknown_policy(capsys):
    assert main(['scale', '--agents', '2', '--tasks', '2', '--episodes', '2', '--policies',
                 'greedy', 'oracle', '--quiet']) == 2
    assert 'oracle' in capsys.readouterr().err


def _timed_run(name, steps, decision_ms):
    steps = np.asarray(steps)
    return CellRun(name, 5, 10, steps, np.zeros(steps.size, bool),
                   np.full(20, decision_ms / 1e3))


def test_the_best_fitting_peer_is_the_best_one_within_the_decision_bar():
    # 5 x 10: the bar is 2 ms; auction_ls is best but too slow, auction best among the rest.
    runs = {'greedy': _timed_run('greedy', [6, 6, 7], 0.1),
            'auction': _timed_run('auction', [5, 5, 6], 1.5),
            'auction_ls': _timed_run('auction_ls', [4, 5, 5], 3.0)}
    cell = cell_report(runs)
    assert cell['decision_bar_ms'] == 2.0
    assert cell['best_peer'] == 'auction_ls' and cell['best_fitting_peer'] == 'auction'
    rows = cell['policies']
    assert not rows['auction_ls']['fits_bar'] and rows['auction']['fits_bar']
    assert rows['auction_ls']['minus_best_fitting_peer'] < 0.0
    assert rows['greedy']['minus_best_fitting_peer'] > 0.0


def test_every_policy_is_paired_with_ortools_on_the_episodes_it_ran():
    # ortools ran the first 3 of 5 episodes: the differences are over those 3.
    runs = {'auction_ls': _timed_run('auction_ls', [5, 6, 7, 9, 9], 1.0),
            'fleet': _timed_run('fleet', [5, 5, 7, 4, 4], 1.0),
            'ortools': _timed_run('ortools', [5, 6, 6], 1000.0)}
    cell = cell_report(runs)
    rows = cell['policies']
    assert cell['best_peer'] == 'auction_ls' and 'minus_ortools' not in rows['ortools']
    assert rows['auction_ls']['minus_ortools'] == pytest.approx(1 / 3)
    assert rows['fleet']['minus_ortools'] == pytest.approx(0.0)
    assert not rows['ortools']['fits_bar']
    report = {'policies': list(runs), 'cells': [cell]}
    lines = ortools_table(report).splitlines()
    assert len(lines) == 2 and 'fleet - ortools' in lines[0] and '+0.333' in lines[1]
    assert ortools_table({'policies': ['fleet'], 'cells': [cell]}) == ''


@pytest.mark.skipif('ortools' in PEER_NAMES, reason='ortools is installed here')
def test_scale_cli_says_the_ortools_column_needs_the_package(capsys):
    assert main(['scale', '--agents', '2', '--tasks', '2', '--episodes', '2',
                 '--ortools-episodes', '2', '--quiet']) == 2
    assert 'pip install ortools' in capsys.readouterr().err


def test_the_heatmap_colour_scale_is_centred_on_one():
    for ratio in (np.array([[0.9, 1.0], [1.02, np.nan]]), np.array([[0.5, 2.0]]),
                  np.array([[1.3, 1.6]])):
        norm = heatmap_norm(ratio)
        assert norm(1.0) == 0.5     # as good as the reference: the colour map's middle
        assert all((norm(r) < 0.5) == (r < 1.0) for r in ratio[np.isfinite(ratio)])
    norm = heatmap_norm(np.array([[0.5, 2.0]]))
    assert (norm.vmin, norm.vmax) == (0.5, 2.0)
