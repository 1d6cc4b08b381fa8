# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Who may command: tokens, Host and Origin, the command rate (pure, no rclpy.init)."""

import pytest

from mission_common.input_guard import RateLimiter
from mission_dashboard.access import AccessError, AccessGate, is_loopback, resolve_token

HOSTS = {'127.0.0.1:8080', 'localhost:8080'}


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.mark.parametrize(('host', 'loopback'), [
    ('127.0.0.1', True), ('127.0.0.5', True), ('::1', True), ('localhost', True),
    ('0.0.0.0', False), ('10.1.2.3', False), ('::', False), ('example.org', False)])
def test_loopback(host, loopback):
    assert is_loopback(host) is loopback


def test_tokens_per_binding():
    token, embed = resolve_token('127.0.0.1', '', None)
    assert embed and len(token) >= 24 and token != resolve_token('127.0.0.1', '', None)[0]
    assert resolve_token('127.0.0.1', 'given', None) == ('given', False)
    assert resolve_token('10.0.0.1', 'given', None) == ('given', False)
    assert resolve_token('10.0.0.1', 'given', ' from-file\n') == ('from-file', False)
    with pytest.raises(AccessError, match="'10.0.0.1' is not loopback"):
        resolve_token('10.0.0.1', '', None)
    with pytest.raises(AccessError, match='token_file is empty'):
        resolve_token('127.0.0.1', 'given', '  \n')


def test_the_gate_refuses_and_counts_each_reason():
    clock = Clock()
    gate = AccessGate('t0ken', HOSTS, RateLimiter(2.0, 2.0, clock=clock))
    assert gate.check(None, '127.0.0.1:8080', None) == (401, 'unauthorized')
    assert gate.check('t0ke', '127.0.0.1:8080', None) == (401, 'unauthorized')
    assert gate.check('t0ken', 'evil.example:8080', None) == (421, 'wrong_host')
    assert gate.check('t0ken', 'localhost:8080', 'http://evil.example') == (403, 'cross_origin')
    assert gate.check('t0ken', 'localhost:8080', 'http://localhost:8080') is None
    assert gate.check('t0ken', '127.0.0.1:8080', None) is None
    assert gate.check('t0ken', '127.0.0.1:8080', None) == (429, 'flood')
    clock.now = 0.5
    assert gate.check('t0ken', '127.0.0.1:8080', None) is None
    gate.count('unknown_task')
    assert gate.counters() == {'unauthorized': 2, 'wrong_host': 1, 'cross_origin': 1,
                               'flood': 1, 'unknown_task': 1}
    gate.set_hosts(None)
    clock.now = 5.0
    assert gate.check('t0ken', 'anything:1', None) is None
