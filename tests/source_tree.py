"""Reading this repository's python sources (for the packaging and contract tests)."""

import ast
from pathlib import Path


def imports_of(path: Path) -> set:
    """Top-level names of the modules ``path`` imports (absolute imports only)."""
    names = set()
    for node in ast.walk(ast.parse(Path(path).read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names
