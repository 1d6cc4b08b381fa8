"""The package checks (mission_common.package_checks) and tools/add_copyright.py, on bad input."""

from pathlib import Path
import shutil
import xml.etree.ElementTree as ET

import pytest

from add_copyright import main as add_copyright
from add_copyright import with_header
from mission_common import package_checks
from mission_common.package_checks import (
    header_problem,
    manifest_problems,
    ruff_command,
    ruff_problems,
    schema_problems,
)

SRC = Path(__file__).resolve().parents[1] / 'src'
HEADER = '# Copyright 2026 Mission Planner Maintainers\n# SPDX-License-Identifier: Apache-2.0\n'
LICENSES = {'Apache-2.0'}


def test_headers_are_checked_after_an_optional_shebang():
    assert header_problem(HEADER + '\n"""Doc."""\n', LICENSES) is None
    assert header_problem('#!/usr/bin/env python3\n' + HEADER, LICENSES) is None
    dual = ('# Copyright 2024-2026, 2027 Someone Else\n'
            '# SPDX-License-Identifier: Apache-2.0 OR MIT\n')
    assert header_problem(dual, LICENSES | {'MIT'}) is None
    assert 'Copyright' in header_problem('"""Doc."""\n', LICENSES)
    assert 'Copyright' in header_problem('', LICENSES)
    assert 'SPDX' in header_problem('# Copyright 2026 Someone\n"""Doc."""\n', LICENSES)
    assert 'MIT' in header_problem(HEADER.replace('Apache-2.0', 'MIT'), LICENSES)


@pytest.mark.parametrize('text', ['', '"""Doc."""\n\nX = 1\n', '#!/usr/bin/env python3\nX = 1\n',
                                  '#!/bin/sh', HEADER + '\nX = 1\n'])
def test_add_copyright_writes_headers_the_check_accepts_once(text):
    once = with_header(text)
    assert header_problem(once, LICENSES) is None
    assert with_header(once) == once
    header = HEADER.splitlines()
    assert [line for line in once.splitlines() if line and line not in header] == [
        line for line in text.splitlines() if line and line not in header]
    assert once.startswith('#!') == text.startswith('#!')


def test_add_copyright_skips_build_output(tmp_path, capsys):
    (tmp_path / 'pkg' / 'build').mkdir(parents=True)
    (tmp_path / 'pkg' / 'a.py').write_text('X = 1\n')
    (tmp_path / 'pkg' / 'build' / 'b.py').write_text('X = 1\n')
    assert add_copyright([str(tmp_path)]) == 0
    assert (tmp_path / 'pkg' / 'a.py').read_text() == HEADER + '\nX = 1\n'
    assert (tmp_path / 'pkg' / 'build' / 'b.py').read_text() == 'X = 1\n'
    assert capsys.readouterr().out.count('added header') == 1


def manifest_with(change):
    root = ET.parse(SRC / 'agent_sim' / 'package.xml').getroot()
    change(root)
    return root


def test_every_package_xml_has_the_schema_structure():
    for pkg in ('mission_common', 'task_server', 'agent_sim', 'mission_planner'):
        assert schema_problems(ET.parse(SRC / pkg / 'package.xml').getroot()) == [], pkg


def move_license_last(root):
    lic = root.find('license')
    root.remove(lic)
    root.append(lic)


@pytest.mark.parametrize(('change', 'problem'), [
    (move_license_last, '<license> is unknown or out of order'),
    (lambda r: r.remove(r.find('description')), '<description> is required'),
    (lambda r: r.set('format', '2'), "format is '2'"),
    (lambda r: setattr(r.find('version'), 'text', '1.0'), '<version>'),
    (lambda r: r.find('maintainer').set('email', 'nobody'), 'email'),
    (lambda r: setattr(r.find('exec_depend'), 'text', ' '), '<exec_depend> is empty'),
    (lambda r: r.insert(0, ET.Element('nonsense')), '<nonsense>'),
])
def test_schema_problems_are_found(change, problem):
    problems = schema_problems(manifest_with(change))
    assert any(problem in p for p in problems), problems


@pytest.fixture
def fake_package(tmp_path):
    """Return a copy of agent_sim (package.xml, setup.cfg, code, tests) in a folder of its name."""
    root = tmp_path / 'agent_sim'
    shutil.copytree(SRC / 'agent_sim', root,
                    ignore=shutil.ignore_patterns('__pycache__', 'build', '*.egg-info'))
    return root


def test_manifest_problems_name_what_is_missing(fake_package):
    cfg = fake_package / 'setup.cfg'
    cfg.write_text(cfg.read_text().replace('test =\n    pytest\n', ''))
    xml = fake_package / 'package.xml'
    xml.write_text(xml.read_text().replace('<exec_depend>python3-numpy</exec_depend>', '')
                   .replace('<test_depend>python3-yaml</test_depend>', ''))
    (fake_package / 'renamed').mkdir()
    tool, problems = manifest_problems(fake_package)
    text = '\n'.join(problems)
    assert "<exec_depend> for ['python3-numpy']" in text
    assert any('<test_depend> for' in p and "'python3-yaml'" in p for p in problems), text
    assert 'colcon test would run no tests' in text
    moved = fake_package.rename(fake_package.parent / 'other_name')
    assert any("differs from the folder 'other_name'" in p for p in manifest_problems(moved)[1])


@pytest.mark.skipif(ruff_command() is None, reason='ruff is not installed')
def test_ruff_finds_style_and_docstring_problems_with_the_stack_rules(fake_package):
    (fake_package / 'agent_sim' / 'bad.py').write_text(
        'import os\nimport agent_sim\nimport numpy\n\n\ndef f():\n    """bad."""\n'
        '    return "x" + ' + repr('y' * 90) + '\n')
    codes = {p.split(': ', 1)[1].split()[0] for p in ruff_problems(fake_package)}
    assert {'F401', 'I001', 'Q000', 'E501', 'D403'} <= codes
    assert all(p.startswith('agent_sim/bad.py:') for p in ruff_problems(fake_package))


def test_the_lint_rules_are_the_repository_rules():
    assert package_checks.lint_config().read_bytes() == (
        SRC / 'mission_common' / 'lint' / 'ruff.toml').read_bytes()
