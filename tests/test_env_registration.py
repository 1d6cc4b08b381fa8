"""MissionPlanning-v0 is made by id in a fresh interpreter; mission_planner needs no gymnasium."""

import subprocess
import sys
import textwrap

from mission_common.testing import child_env


def run_fresh(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter that imports the packages from the source tree."""
    return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120, env=child_env())


def test_make_by_module_qualified_id_imports_nothing_beforehand():
    proc = run_fresh("""
        import sys
        import gymnasium as gym
        assert 'mission_planner.learning.env' not in sys.modules
        env = gym.make('mission_planner.learning.env:MissionPlanning-v0', n_tasks=3,
                       encoding='order', max_steps=7)
        inner = env.unwrapped
        assert type(inner).__name__ == 'MissionEnv'
        assert (inner.config.n_tasks, inner.encoding.name, inner.max_steps) == (3, 'order', 7)
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        print('ok')
    """)
    assert proc.returncode == 0 and proc.stdout.strip() == 'ok', proc.stderr[-3000:]


def test_importing_the_env_module_registers_the_single_and_vector_env():
    proc = run_fresh("""
        import gymnasium as gym
        import mission_planner.learning.env
        spec = gym.spec('MissionPlanning-v0')
        assert spec.entry_point == 'mission_planner.learning.env:MissionEnv'
        assert spec.vector_entry_point == 'mission_planner.learning.env:MissionVectorEnv'
        env = gym.make('MissionPlanning-v0')
        env.reset(seed=1)
        envs = gym.make_vec('MissionPlanning-v0', num_envs=3,
                            vectorization_mode='vector_entry_point')
        obs, _ = envs.reset(seed=1)
        assert type(envs).__name__ == 'MissionVectorEnv' and obs.shape == (3,)
        print('ok')
    """)
    assert proc.returncode == 0 and proc.stdout.strip() == 'ok', proc.stderr[-3000:]


def test_mission_planner_modules_other_than_env_do_not_import_gymnasium():
    proc = run_fresh("""
        import importlib, pkgutil, sys
        import mission_planner
        names = [m.name for m in pkgutil.walk_packages(mission_planner.__path__,
                                                       'mission_planner.')]
        env = 'mission_planner.learning.env'
        assert env in names and 'mission_planner.mission_figure' in names
        for name in names:
            if name != env:
                importlib.import_module(name)
        assert 'gymnasium' not in sys.modules, 'gymnasium imported'
        print(len(names))
    """)
    assert proc.returncode == 0 and int(proc.stdout.strip()) > 20, proc.stderr[-3000:]
