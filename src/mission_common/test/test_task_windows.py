# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""``tasks/windows``: the mission start and the time windows, round trip and validation."""

import math

import numpy as np
import pytest

from mission_common.messages import RejectedInput
from mission_common.task_windows import windows_from_msg, windows_msg


def test_windows_round_trip_with_the_mission_start_first():
    msg = windows_msg(1234.5, [0.0, 2.0], [math.inf, 9.0])
    assert msg.layout.data_offset == 1 and list(msg.data) == [1234.5, 0.0, math.inf, 2.0, 9.0]
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('tasks', 2, 4),
                                                                    ('window', 2, 2)]
    start, window_open, window_close = windows_from_msg(msg, n_tasks=2)
    assert start == 1234.5
    np.testing.assert_array_equal(window_open, [0.0, 2.0])
    np.testing.assert_array_equal(window_close, [math.inf, 9.0])
    assert windows_from_msg(windows_msg(0.0, [], []))[1].size == 0


def reason(msg, **kwargs):
    with pytest.raises(RejectedInput) as info:
        windows_from_msg(msg, **kwargs)
    return info.value.reason


def test_malformed_windows_are_rejected_with_a_reason():
    good = windows_msg(10.0, [0.0, 1.0], [5.0, math.inf])
    assert reason(good, n_tasks=3) == 'wrong_size'
    msg = windows_msg(10.0, [0.0, 1.0], [5.0, math.inf])
    msg.layout.data_offset = 0
    assert reason(msg) == 'wrong_layout'
    msg = windows_msg(10.0, [0.0, 1.0], [5.0, math.inf])
    msg.data = list(msg.data)[:-1]
    assert reason(msg) == 'wrong_size'
    assert reason(windows_msg(math.nan, [0.0], [1.0])) == 'non_finite_start'
    for window_open, window_close in ((2.0, 1.0), (math.nan, 1.0), (0.0, math.nan),
                                      (-1.0, 1.0), (math.inf, math.inf)):
        assert reason(windows_msg(0.0, [window_open], [window_close])) == 'bad_window'


def test_a_start_far_from_the_receivers_clock_and_oversized_arrays_are_rejected():
    now = 1.8e9   # seconds of a system clock
    ok = windows_msg(now - 30.0, [0.0] * 4, [5.0] * 4)
    assert windows_from_msg(ok, now=now)[0] == now - 30.0
    # Start 0 (1970): every task would look late; a start in the future, equally wrong.
    assert reason(windows_msg(0.0, [0.0] * 4, [5.0] * 4), now=now) == 'implausible_start'
    assert reason(windows_msg(now + 3600.0, [0.0] * 4, [5.0] * 4),
                  now=now) == 'implausible_start'
    # A simulated clock (use_sim_time) starts at 0: a start near it is fine.
    assert windows_from_msg(windows_msg(0.0, [0.0], [1.0]), now=12.0)[0] == 0.0
    # 500,000 values for a mission of tasks/poses' size: refused before it is read.
    huge = windows_msg(now, [0.0] * 249_999, [1.0] * 249_999)
    with pytest.raises(RejectedInput) as info:
        windows_from_msg(huge, now=now)
    assert info.value.reason == 'wrong_size' and 'at most' in info.value.detail
    # The size message says what was expected.
    short = windows_msg(now, [0.0] * 4, [1.0] * 4)
    short.data = list(short.data)[:-1]
    with pytest.raises(RejectedInput) as info:
        windows_from_msg(short)
    assert info.value.detail == '8 values for 4 tasks: expected 9 (the start, 2 per task)'
