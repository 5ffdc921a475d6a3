"""What each entry point imports: ``watermaze --help`` and ``--version`` import no heavy module and
answer in a fraction of a second; no module of the project imports torch, Stable-Baselines3 or Ray
when it is imported (only the functions that train a deep-RL agent or start Ray do), so no command
that runs no deep-RL method, and no pool worker, pays for them; the lazy packages still give
their public names."""

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DEEP = ("torch", "stable_baselines3", "ray")
"""Imported only where a deep-RL agent is trained or built, or Ray started."""
HEAVY = (*DEEP, "matplotlib", "mujoco", "numba", "cv2", "networkx", "scipy")
"""What a command's code needs and ``watermaze --help`` does not (each 0.1 to 1.6 s to import)."""


def run_cli(*argv: str) -> tuple[int, str, set[str]]:
    """Run ``watermaze ARGV`` in a fresh interpreter: (exit code, stdout, the modules in ``sys.modules``
    as it ends). ``sys.modules`` rather than ``-X importtime``, which leaves out the modules imported
    by ``importlib.import_module``."""
    code = ("import json, sys\nfrom watermaze_mj.cli import main\n"
            "try:\n    rc = main(sys.argv[1:])\nexcept SystemExit as exc:\n    rc = exc.code\n"
            "print('\\nmodules:', json.dumps([rc, sorted(sys.modules)]))\n")
    res = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, cwd=ROOT, timeout=300)
    out, _, last = res.stdout.rpartition("\nmodules: ")
    assert res.returncode == 0 and last, res.stderr[-2000:]
    rc, modules = json.loads(last)
    return rc, out, set(modules)


def tops(modules) -> set[str]:
    return {m.split(".")[0] for m in modules}


@pytest.mark.parametrize("flag", ["--help", "--version"])
def test_help_and_version_import_no_heavy_module_and_no_command(flag):
    rc, out, modules = run_cli(flag)
    assert rc == 0
    assert tops(modules) & set(HEAVY) == set()
    assert {m for m in modules if m.startswith("watermaze_mj.commands.")} == set()  # the registry names them
    assert not {"watermaze_mj.maze", "watermaze_mj.config", "perception.colours", "navigation.base"} & modules
    if flag == "--help":
        assert "reproduce" in out and "table1" in out


def test_help_takes_under_half_a_second_of_cpu():
    """The best of three runs, in CPU time (user + system) of the child, which a loaded machine
    inflates less than the wall clock."""
    times = []
    for _ in range(3):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run([sys.executable, "-m", "watermaze_mj.cli", "--help"], capture_output=True, cwd=ROOT,
                             timeout=60)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        assert res.returncode == 0
        times.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    assert min(times) < 0.5, times


def test_a_command_imports_its_own_module_only():
    rc, out, modules = run_cli("export", "--help")
    assert rc == 0 and "--format" in out and " Hz)" in out  # the frame rate, from the module
    assert {m for m in modules if m.startswith("watermaze_mj.commands.")} == {"watermaze_mj.commands.export"}
    assert tops(modules) & set(DEEP) == set()


def test_every_command_of_the_registry_names_functions_that_exist():
    """The registry's ``module:function`` names are resolved only when a command runs: each, checked here."""
    import pkgutil

    from watermaze_mj import commands
    from watermaze_mj.commands import COMMANDS, resolve

    for name, (help_, fn) in COMMANDS.items():
        assert help_ and "\n" not in help_, name
        for ref in (fn.run, fn.arguments):
            assert callable(resolve(ref)), (name, ref)
    named = {ref.partition(":")[0].lstrip(".") for _, fn in COMMANDS.values() for ref in (fn.run, fn.arguments)}
    assert named == {m.name for m in pkgutil.iter_modules(commands.__path__)}  # no command module left out


def deep_modules_after_importing(names: list[str]) -> tuple[int, list[str]]:
    """In this process (a pool worker): import ``names``; (the process id, the deep-RL modules imported)."""
    import importlib

    for name in names:
        importlib.import_module(name)
    return os.getpid(), sorted(m for m in sys.modules if m.split(".")[0] in DEEP)


def project_modules() -> list[str]:
    out = []
    for package in ("watermaze_mj", "perception", "navigation"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


@pytest.mark.slow
def test_a_pool_worker_importing_every_module_of_the_project_imports_no_deep_rl_library():
    """A spawned worker imports its task function's module (``watermaze_mj/pipelines/reproduce.py``
    for a reproduction's tasks, which imports ``experiments/rl.py``); any module may hold one."""
    from watermaze_mj.infra.pool import process_pool

    modules = project_modules()
    assert "watermaze_mj.experiments.rl" in modules and "watermaze_mj.pipelines.reproduce" in modules
    pool = process_pool(1)
    try:
        pid, deep = pool.submit(deep_modules_after_importing, modules).result(timeout=300)
    finally:
        pool.shutdown()
    assert pid != os.getpid() and deep == []


@pytest.mark.slow
def test_evaluating_the_random_navigator_imports_no_deep_rl_library(tmp_path):
    """A real command on the fast path, in a fresh interpreter, its modules listed as it exits."""
    argv = ["evaluate", "--navigator", "random", "--sim", "kinematic", "--camera", "analytic", "--episodes", "3",
            "--workers", "1", "--out", str(tmp_path)]
    code = ("import sys\nfrom watermaze_mj.cli import main\n"
            f"rc = main({argv!r})\n"
            f"print(rc, sorted(m for m in sys.modules if m.split('.')[0] in {DEEP!r}))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300,
                         env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip().splitlines()[-1] == "0 []"
    assert (tmp_path / "episodes-random.csv").exists()


@pytest.mark.slow
def test_the_lazy_packages_give_their_public_names():
    code = ("import sys, gymnasium as gym, watermaze_mj as wm, navigation, perception\n"
            "assert not {'watermaze_mj.maze', 'watermaze_mj.config', 'navigation.graph', 'perception.blobs'} & set(sys.modules)\n"
            "assert 'WaterMaze-v0' in gym.registry and 'WaterMazeFast-v0' in gym.registry\n"
            "from perception import perceive\n"
            "assert perceive is sys.modules['perception.blobs'].perceive\n"
            "for pkg in (wm, navigation, perception):\n"
            "    assert all(getattr(pkg, name) is not None for name in pkg.__all__), pkg\n"
            "assert wm.WaterMaze.__module__ == 'watermaze_mj.maze' and wm.Config.__module__ == 'watermaze_mj.config'\n"
            "assert navigation.GraphNavigator.__module__ == 'navigation.graph'\n"
            "assert navigation.REGISTRY['graph'] is navigation.GraphNavigator\n"
            "try:\n    navigation.NoSuchName\nexcept AttributeError as e:\n    print(e)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "module 'navigation' has no attribute 'NoSuchName'"


@pytest.mark.slow
def test_without_the_rl_extra_training_an_agent_is_a_one_line_error_before_anything_is_made(tmp_path):
    """torch and SB3 made unimportable (``sys.modules[name] = None``): ``train-rl`` says what to
    install, exit code 2, and creates no folder."""
    out = tmp_path / "rl"
    code = ("import sys\nsys.modules['torch'] = sys.modules['stable_baselines3'] = None\n"
            "from watermaze_mj.cli import main\n"
            f"print(main(['train-rl', '--algo', 'ppo', '--steps', '10', '--out', {str(out)!r}]))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0 and res.stdout.split() == ["2"], res.stderr[-2000:]
    [line] = res.stderr.strip().splitlines()
    assert "need Stable-Baselines3 and torch: pip install 'watermaze-mj[rl]'" in line
    assert not out.exists()
