# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Finding a package's data files: the installed share directory, else the source tree."""

from pathlib import Path
import sys

from ament_index_python.packages import get_package_share_directory


def package_file(package: str, relative, source_root) -> Path | None:
    """Return ``<share>/<package>/<relative>`` if it exists, else ``<source_root>/<relative>``.

    The share directory is the ament index's, else the one in this interpreter's prefix.

    :param source_root: the package's folder in the source tree (used when it is not installed
        or the installed copy lacks the file); returns None when neither has it.
    """
    candidates = []
    try:
        candidates.append(Path(get_package_share_directory(package)) / relative)
    except (LookupError, OSError):  # not installed, or no AMENT_PREFIX_PATH at all
        pass
    # A pip install into this interpreter's prefix, when AMENT_PREFIX_PATH does not name it.
    candidates.append(Path(sys.prefix, 'share', package, relative))
    candidates.append(Path(source_root) / relative)
    return next((path for path in candidates if path.exists()), None)
