"""benchmarks.leaderboard as a package: its --help, its imports, and single-threaded workers."""

import dataclasses
import inspect
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

from benchmarks.leaderboard.data.config import Config
from benchmarks.leaderboard.run.cli import main
from benchmarks.leaderboard.run.execute import local_pool
from benchmarks.leaderboard.run.threads import THREAD_VARIABLES
from tests.paths import ROOT


def test_help_exits_0_and_names_every_option_with_its_meaning(capsys):
    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for field in dataclasses.fields(Config):
        option = "--" + field.name.rstrip("_").replace("_", "-")  # set_: --set
        assert option in text, option
    # tyro takes each option's help from the field's docstring: every field has one
    source = inspect.getsource(Config)
    for field in dataclasses.fields(Config):
        after = source.split(f"    {field.name}:", 1)[1].split("\n", 2)[1].strip()
        assert after.startswith('"""'), field.name
    for default in ("(default: quick)", "(default: the preset's)", "(default: all seeds)"):
        assert default in text  # the defaults this package states for tyro (config._shown)


def test_importing_the_package_writes_no_environment_variable():
    code = """if True:
        import importlib, json, os, pkgutil
        before = dict(os.environ)
        import benchmarks.leaderboard as package
        for m in pkgutil.iter_modules(package.__path__):
            if m.name != "__main__":
                importlib.import_module(f"benchmarks.leaderboard.{m.name}")
        print(json.dumps(dict(os.environ) == before))
    """
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, check=True
    )
    assert json.loads(out.stdout) is True


def _worker_state():
    """In a worker: its thread variables, OS threads after a numpy matmul, and SIGINT's handler."""
    import numpy as np

    a = np.ones((300, 300))
    a @ a
    status = Path("/proc/self/status").read_text() if Path("/proc/self").is_dir() else ""
    threads = re.search(r"Threads:\s*(\d+)", status)
    return (
        {k: os.environ.get(k) for k in THREAD_VARIABLES},
        int(threads.group(1)) if threads else None,
        signal.getsignal(signal.SIGINT) == signal.SIG_IGN,
    )


def test_local_workers_run_numpy_on_one_thread_and_leave_ctrl_c_to_the_parent(monkeypatch):
    for name in THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)  # only the workers' initializer sets them
    with local_pool(1) as pool:
        variables, threads, ignores_sigint = pool.submit(_worker_state).result()
    assert variables == dict.fromkeys(THREAD_VARIABLES, "1")
    assert threads in (1, None)  # an OpenBLAS pool would add threads (on a multi-core machine)
    assert ignores_sigint


def test_library_code_never_imports_from_benchmarks():
    pattern = re.compile(r"^\s*(from|import)\s+benchmarks\b", re.MULTILINE)
    sources = [p for pkg in ("ps_envs", "ps_solvers") for p in (ROOT / pkg).rglob("*.py")]
    assert sources and not [p for p in sources if pattern.search(p.read_text())]
