"""Insert the copyright and license header at the top of every .py file under src/.

Usage: ``python tools/add_copyright.py [PATH ...]`` (files or folders; default: src/). The
header goes after a shebang line, if any, and is followed by one blank line; a file that
already starts with a copyright line is left alone, so running it twice changes nothing. Each
package's ``test/test_copyright.py`` checks the result (mission_common.package_checks).
"""

import argparse
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
HEADER = ['# Copyright 2026 Mission Planner Maintainers', '# SPDX-License-Identifier: Apache-2.0']
#: Folders holding build output or caches (as in mission_common.package_checks).
SKIP_DIRS = {'build', 'install', 'log', '__pycache__', '.pytest_cache', '.ruff_cache',
             '.hypothesis'}


def with_header(text):
    """Return ``text`` with the header inserted, or unchanged if it starts with a copyright."""
    lines = text.splitlines(keepends=True)
    shebang = lines[:1] if lines and lines[0].startswith('#!') else []
    rest = lines[len(shebang):]
    if rest and rest[0].startswith('# Copyright '):
        return text
    if shebang and not shebang[0].endswith('\n'):
        shebang = [shebang[0] + '\n']
    header = [line + '\n' for line in HEADER]
    return ''.join(shebang + header + (['\n'] + rest if rest else []))


def python_files(paths):
    """Yield the .py files of ``paths`` (files, or folders searched recursively)."""
    for path in paths:
        if path.is_file():
            yield path
            continue
        for found in sorted(path.rglob('*.py')):
            parts = found.relative_to(path).parts[:-1]
            if not any(p in SKIP_DIRS or p.endswith('.egg-info') for p in parts):
                yield found


def main(argv=None):
    """Add the header where it is missing; print each file changed; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('paths', nargs='*', type=Path, default=[ROOT / 'src'],
                        help='files or folders (default: src/)')
    args = parser.parse_args(argv)
    for path in python_files(args.paths):
        text = path.read_text(encoding='utf-8')
        new = with_header(text)
        if new != text:
            path.write_text(new, encoding='utf-8')
            print(f'added header: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
