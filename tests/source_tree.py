"""Reading this repository's python sources (for the packaging and contract tests)."""

from mission_common.package_checks import imports_of

__all__ = ['imports_of']
