# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The observer's model on disk: a planner that restarts remembers the world it learned.

A detour zone is learned from the samples of robots driving through it, and one mission holds
few of them: a planner that starts from the nominal model every run learns little of the zone
before the mission ends. With the planner's ``model_file`` parameter the observer's samples
(per agent and region: the weight and the weighted log-rate sum of
:class:`~.estimator.ProgressObserver`) are read at start when the file exists,
and written when a mission completes and at shutdown, so the next run starts where this one
ended (the same world: the same grid and world size).

The file is JSON, one record per agent name (agents of the file that are not in the fleet are
kept for a later run; fleet agents without a record start nominal)::

    {"format": "mission_planner.observer/1", "grid": 4, "world_size": 4.0, "speed": 1.48,
     "agents": {"robot1": {"weight": [16 numbers], "ysum": [16 numbers], "samples": 120}}}

A file that does not fit (another grid or world, bad numbers) is refused as a whole with a
:class:`ModelFileError` naming the reason; the planner then starts nominal. Writes go to a
temporary file renamed over the old one, so a crash never leaves half a file. Pure: the
standard library (the arrays are the observer's).
"""

import json
import math
import os
from pathlib import Path
import stat
import tempfile

from mission_planner.observer.estimator import ProgressObserver

FORMAT = 'mission_planner.observer/1'
#: Most bytes a model file may hold (one is a few kilobytes per agent).
MAX_MODEL_BYTES = 16 << 20


class ModelFileError(ValueError):
    """A model file that cannot be read or does not fit this planner."""


def read_bounded(path: Path, limit: int) -> str:
    """Return the text of the regular file ``path``, at most ``limit`` bytes.

    Opened without blocking and checked to be a regular file before anything is read: a FIFO
    would block the start-up (and the stop signals with it), a device like ``/dev/zero``
    never ends. :raises ModelFileError: not a regular file, or larger than ``limit``.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ModelFileError(f'{path}: not a regular file')
    with os.fdopen(fd, 'rb') as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ModelFileError(f'{path}: larger than {limit} bytes: not a model file')
    return data.decode('utf-8')


def model_record(observer: ProgressObserver, agent_names, kept: dict | None = None) -> dict:
    """Return the JSON-ready record of ``observer`` (``kept``: other agents' records to keep)."""
    agents = dict(kept or {})
    for i, name in enumerate(agent_names):
        weight, ysum, samples = observer.agent_record(i)
        agents[name] = {'weight': weight.tolist(), 'ysum': ysum.tolist(), 'samples': samples}
    return {'format': FORMAT, 'grid': observer.params.grid, 'world_size': observer.world_size,
            'speed': observer.speed, 'agents': agents}


def restore_record(observer: ProgressObserver, agent_names, record: dict) -> int:
    """Load ``record`` into ``observer``; return how many fleet agents had a record.

    A record made at another nominal speed is rebased (its log rates were relative to that
    speed). :raises ModelFileError: the record does not fit (nothing is loaded then).
    """
    try:
        if record.get('format') != FORMAT:
            raise ModelFileError(f"not an observer model (format {record.get('format')!r})")
        if int(record['grid']) != observer.params.grid or not math.isclose(
                float(record['world_size']), observer.world_size):
            raise ModelFileError(
                f"made for grid {record['grid']} over {record['world_size']} m, this planner "
                f'has grid {observer.params.grid} over {observer.world_size} m')
        speed = float(record['speed'])
        if not (math.isfinite(speed) and speed > 0):
            raise ModelFileError(f'bad nominal speed {speed}')
        rebase = math.log(speed / observer.speed)
        rows = []
        for i, name in enumerate(agent_names):
            entry = record['agents'].get(name)
            if entry is not None:
                # Every row is checked before any is taken: a file loads whole or not at all.
                weight, ysum = observer.check_record(entry['weight'], entry['ysum'])
                rows.append((i, weight, ysum + rebase * weight, int(entry['samples'])))
    except ModelFileError:
        raise
    except (KeyError, TypeError, AttributeError) as exc:
        raise ModelFileError(f'malformed observer model ({exc!r})') from None
    except ValueError as exc:   # a record that does not fit (check_record), a bad count
        raise ModelFileError(str(exc)) from None
    for row in rows:
        observer.restore_agent(*row)
    return len(rows)


class ModelFile:
    """The planner's ``model_file``: read at start, written at mission end and shutdown.

    :param path: the file ('' or None: no file, every method does nothing).
    :param agent_names: the fleet, in the observer's agent order.
    """

    def __init__(self, path, agent_names):
        self.path = Path(path).expanduser() if path else None
        self.agent_names = tuple(agent_names)
        self.state = 'none' if self.path is None else 'new'
        self._others = {}   # records of agents not in this fleet, written back unchanged
        self._complete = False

    def load(self, observer: ProgressObserver) -> str:
        """Load the file into ``observer`` if it exists; return what happened, for the log.

        :raises ModelFileError: the file exists but cannot be read or does not fit.
        """
        if self.path is None or not self.path.exists():
            return 'no model file' if self.path is None else f'{self.path}: new'
        try:
            record = json.loads(read_bounded(self.path, MAX_MODEL_BYTES))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModelFileError(f'{self.path}: cannot read ({exc})') from None
        try:
            if not isinstance(record, dict):
                raise ModelFileError('not a JSON object')
            count = restore_record(observer, self.agent_names, record)
        except ModelFileError as exc:
            raise ModelFileError(f'{self.path}: {exc}') from None
        self._others = {k: v for k, v in record['agents'].items() if k not in self.agent_names}
        self.state = f'loaded {count} agents'
        return f'{self.path}: {self.state}, {int(observer.samples.sum())} samples'

    def load_or_warn(self, observer: ProgressObserver, logger) -> None:
        """:meth:`load`, logging the outcome (a refused file: a warning, the nominal model)."""
        try:
            logger.info(f'observer model {self.load(observer)}')
        except ModelFileError as exc:
            self.state = f'rejected: {exc}'
            logger.warning(f'observer model refused, starting nominal: {exc}')

    def on_progress(self, complete: bool, observer: ProgressObserver, logger) -> None:
        """Note whether the mission is complete; write the model when it just became so."""
        if complete and not self._complete:
            self.save_or_warn(observer, logger, 'mission complete')
        self._complete = complete

    def save_or_warn(self, observer: ProgressObserver, logger, why: str) -> None:
        """:meth:`save`, logging the outcome (an unwritable file: a warning)."""
        try:
            if (path := self.save(observer)) is not None:
                logger.info(f'observer model written to {path} ({why})')
        except OSError as exc:
            logger.warning(f'observer model not written ({why}): {exc}')

    def save(self, observer: ProgressObserver) -> Path | None:
        """Write ``observer``'s model (atomically); None when there is no file to write.

        A file refused at start is left as it is (it may be another planner's).

        :raises OSError: the directory cannot be written.
        """
        if self.path is None or self.state.startswith('rejected'):
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(model_record(observer, self.agent_names, self._others))
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix='.tmp')
        try:
            with os.fdopen(fd, 'w') as out:
                out.write(text)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return self.path
