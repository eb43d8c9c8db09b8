"""Reruns, resume, SIGTERM / SIGINT of the leaderboard, and ps-solve's --out (issue 7, part 1)."""

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.data.model import Label, Run, finished
from benchmarks.leaderboard.run.cli import main
from ps_solvers import runner
from ps_solvers.cli import main as ps_solve
from tests.paths import ROOT
from tests.rowkit import as_rows, read_dicts, untimed_rows

EPOCHS = 2
ARGS = ["--tasks", "LQR3", "PendulumFixed", "--solvers", "DMD", "REPS", "--seeds", "6"]
ARGS += ["--seeds-per-job", "1", "--episodes", "10", "--eval-episodes", "10"]
ARGS += ["--epochs", str(EPOCHS)]
RUNS = 2 * 2 * 6  # tasks x solvers x seeds; with --seeds-per-job 1 also the number of jobs


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted in-process run of ARGS: (its directory, its rows)."""
    out = tmp_path_factory.mktemp("reference") / "run"
    assert main(["--out", str(out), *ARGS, "--jobs", "1", "--quiet"]) == 0
    rows = untimed_rows(out)
    assert len(rows) == RUNS * EPOCHS
    return out, rows


def _copy(reference, tmp_path, keep=lambda row: True):
    """A copy of the reference directory whose results.jsonl holds only the rows ``keep`` says."""
    out = tmp_path / "copy"
    shutil.copytree(reference[0], out)
    rows = read_dicts(str(out / store.RESULTS))
    (out / store.RESULTS).write_text("".join(json.dumps(r) + "\n" for r in rows if keep(r)))
    return out


def test_rerun_on_a_finished_directory_only_rewrites_the_report(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path)
    before = (out / store.RESULTS).read_bytes()
    for name in ("leaderboard.md", "overview.png", "LQR3-v0.png"):
        (out / name).unlink()
    argv = ["--out", str(out), *ARGS, "--jobs", "2", "--resume", "--quiet"]  # 2: no empty pool
    assert main(argv) == 0
    assert f"all {RUNS} runs finished already" in capsys.readouterr().out
    assert (out / store.RESULTS).read_bytes() == before
    for name in ("leaderboard.md", "overview.png", "LQR3-v0.png"):
        assert (out / name).stat().st_size > 0


def test_resume_says_how_many_runs_are_finished_and_the_bar_starts_there(
    reference, tmp_path, capsys
):
    out = _copy(reference, tmp_path, keep=lambda r: r["task"] == "ps_envs/LQR3-v0")
    done = RUNS // 2
    assert main(["--out", str(out), *ARGS, "--jobs", "1", "--resume"]) == 0
    captured = capsys.readouterr()
    assert f"{done} of {RUNS} runs finished, running the rest" in captured.out
    counts = re.findall(rf"(\d+)/{RUNS} ", captured.err)  # tqdm's frames, first to last
    assert counts[0] == str(done) and counts[-1] == str(RUNS)
    assert untimed_rows(out) == reference[1]


def test_resume_reruns_a_run_that_lacks_its_last_epoch(reference, tmp_path, capsys):
    def keep(r):
        return not (r["task"] == "ps_envs/PendulumFixed-v0" and r["seed"] == 5)

    rows = read_dicts(str(reference[0] / store.RESULTS))
    lacking = [r for r in rows if keep(r) or r["epoch"] < EPOCHS]
    assert len(lacking) == len(rows) - 2  # DMD and REPS each lack the last epoch of seed 5
    assert Run("ps_envs/PendulumFixed-v0", Label("DMD"), 5) not in finished(
        as_rows(lacking), EPOCHS
    )
    assert len(finished(as_rows(lacking), EPOCHS)) == RUNS - 2
    out = _copy(reference, tmp_path, keep=lambda r: keep(r) or r["epoch"] < EPOCHS)
    assert main(["--out", str(out), *ARGS, "--jobs", "1", "--resume", "--quiet"]) == 0
    assert f"{RUNS - 2} of {RUNS} runs finished" in capsys.readouterr().out
    assert untimed_rows(out) == reference[1]


def _stat(pid):
    """``(state, session id)`` of process ``pid`` from /proc, or None if there is none."""
    try:
        stat = Path("/proc", str(pid), "stat").read_text()
    except (OSError, ValueError):  # not a process, or it ended meanwhile
        return None
    state, _, _, session = stat[stat.rindex(")") + 2 :].split()[:4]
    return state, int(session)


def _session(sid):
    """PIDs of the processes of session ``sid`` that are not zombies (from /proc)."""
    pids = []
    for name in os.listdir("/proc"):
        st = _stat(name) if name.isdigit() else None
        if st is not None and st[1] == sid and st[0] != "Z":
            pids.append(int(name))
    return pids


def _wait(condition, seconds):
    deadline = time.monotonic() + seconds
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return condition()


def _start_mid_run(tmp_path):
    """Starts the leaderboard (2 workers) in its own session; returns once a job's rows are in."""
    out, err = tmp_path / "run", tmp_path / "stderr.txt"
    argv = ["--out", str(out), *ARGS, "--jobs", "2", "--quiet"]
    with open(err, "w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "benchmarks.leaderboard", *argv],
            cwd=ROOT,
            start_new_session=True,  # its own session and process group, pid = sid = pgid
            stdout=subprocess.DEVNULL,
            stderr=stderr,
        )
    results = out / store.RESULTS
    assert _wait(lambda: results.exists() and results.stat().st_size > 0, 120)
    return proc, out, err, argv


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads processes from /proc")
@pytest.mark.parametrize(
    ("signum", "to_group", "status"),
    [(signal.SIGTERM, False, 143), (signal.SIGINT, True, 130)],
    ids=["SIGTERM to the parent", "SIGINT to the group (Ctrl-C)"],
)
def test_a_signal_stops_every_process_and_resume_completes(
    reference, tmp_path, signum, to_group, status
):
    proc, out, err, argv = _start_mid_run(tmp_path)
    (os.killpg if to_group else os.kill)(proc.pid, signum)
    sent = time.monotonic()
    assert proc.wait(timeout=10) == status
    assert _wait(lambda: not _session(proc.pid), 10 - (time.monotonic() - sent)), _session(proc.pid)
    lines = err.read_text().splitlines()
    assert len(lines) == 1, lines  # one line (no traceback, no warning), then:
    (line,) = lines
    assert line.startswith(f"{signal.Signals(signum).name}: stopped with ")
    command = shlex.split(line.split("resume with: ")[1])
    assert command[:3] == ["python", "-m", "benchmarks.leaderboard"] and "--resume" in command
    assert 0 < len(untimed_rows(out)) < RUNS * EPOCHS  # interrupted mid-run, no torn line
    assert main([*command[3:], "--jobs", "1"]) == 0  # the printed command (in this process)
    assert untimed_rows(out) == reference[1]
    doc = json.loads((out / store.RUN).read_text())  # the stopped invocation's time is kept
    assert len(doc["invocations"]) == 2 and doc["earlier_invocations_unrecorded"] is False


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads processes from /proc")
def test_a_run_killed_outright_resumes_and_its_record_says_an_invocation_is_missing(
    reference, tmp_path
):
    proc, out, err, argv = _start_mid_run(tmp_path)
    os.killpg(proc.pid, signal.SIGKILL)  # no handler runs: its wall time is lost
    proc.wait(timeout=10)
    assert _wait(lambda: not _session(proc.pid), 10), _session(proc.pid)
    assert main([*argv, "--resume", "--jobs", "1"]) == 0
    assert untimed_rows(out) == reference[1]
    doc = json.loads((out / store.RUN).read_text())
    assert len(doc["invocations"]) == 1 and doc["earlier_invocations_unrecorded"] is True


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads processes from /proc")
def test_a_killed_worker_stops_the_run_with_an_error_instead_of_a_hang(reference, tmp_path):
    """multiprocessing.Pool loses a dead worker's job for good; the run must not wait forever."""
    proc, out, err, argv = _start_mid_run(tmp_path)
    workers = [p for p in _session(proc.pid) if p != proc.pid and b"spawn_main" in _cmdline(p)]
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    assert proc.wait(timeout=20) == 1
    assert _wait(lambda: not _session(proc.pid), 10), _session(proc.pid)
    text = err.read_text()
    assert "Traceback" not in text, text
    line = next(x for x in text.splitlines() if x.startswith("error: "))
    assert line.startswith("error: a leaderboard worker process died") and "--resume" in line
    assert main([*argv, "--resume", "--jobs", "1"]) == 0
    assert untimed_rows(out) == reference[1]


def _cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read()
    except FileNotFoundError:
        return b""


# ---- ps-solve --out ------------------------------------------------------------------------

SOLVE = ["ps_envs/LQR3-v0", "--solver", "REPS", "--epochs", "1"]


def test_ps_solve_creates_the_missing_folders_of_out(tmp_path):
    out = tmp_path / "a" / "b" / "result.json"
    assert ps_solve([*SOLVE, "--out", str(out)]) == 0
    assert len(json.loads(out.read_text())["history"]) == 1
    assert os.listdir(out.parent) == ["result.json"]  # no temporary file left


def test_ps_solve_refuses_an_unusable_out_before_any_work(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert ps_solve([*SOLVE, "--out", str(tmp_path / "file" / "result.json")]) == 2
    captured = capsys.readouterr()
    assert "cannot create its folder" in captured.err and "epoch" not in captured.out
    assert ps_solve([*SOLVE, "--out", str(tmp_path)]) == 2  # a folder
    assert "not a writable file path" in capsys.readouterr().err


def test_ps_solve_never_leaves_a_truncated_out(tmp_path, monkeypatch):
    out = tmp_path / "result.json"
    out.write_text('{"old": true}')

    def half_serializable(self):  # json.dump writes '{"history": [1], "mean": ' then fails
        return {"history": [1], "mean": object()}

    monkeypatch.setattr(runner.Result, "to_dict", half_serializable)
    with pytest.raises(TypeError, match="not JSON serializable"):
        ps_solve([*SOLVE, "--out", str(out)])
    assert out.read_text() == '{"old": true}'
    assert os.listdir(tmp_path) == ["result.json"]


def _stubborn(flag):
    """A job that ignores SIGTERM (as a worker stuck on a lock would not exit on it)."""
    import os
    import pathlib
    import signal
    import time

    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    pathlib.Path(flag).write_text(str(os.getpid()))  # the worker's pid: this job's process
    time.sleep(120)


def _alive(pid):
    """Whether process ``pid`` exists and is not a zombie."""
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def test_stopping_the_pool_kills_workers_that_ignore_sigterm(monkeypatch, tmp_path):
    import os
    import signal
    import threading
    import time

    from benchmarks.leaderboard.run import execute

    monkeypatch.setattr(execute, "KILL_AFTER", 1.0)
    pool = execute.local_pool(2)
    flags = [tmp_path / f"started-{i}" for i in range(2)]
    for f in flags:
        pool.submit(_stubborn, str(f))
    started = lambda: all(f.exists() and f.read_text() for f in flags)  # noqa: E731
    deadline = time.monotonic() + 60
    while not started() and time.monotonic() < deadline:
        time.sleep(0.1)  # both workers are inside the job, SIGTERM ignored
    assert started()
    pids = [int(f.read_text()) for f in flags]
    stopper = threading.Thread(target=execute._stop, args=(pool,), daemon=True)
    stopper.start()
    stopper.join(8.0)  # without the SIGKILL fallback, Pool.join would wait forever
    left = [pid for pid in pids if _alive(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)  # clean up before failing
    assert not stopper.is_alive() and not left


def test_a_workers_sigterm_inside_a_finalizer_exits_quietly_a_moment_later():
    """SystemExit raised in a __del__ is printed and swallowed; the handler defers instead."""
    code = (
        "import gc, signal, sys, time\n"
        "from benchmarks.leaderboard.run.threads import init_worker\n"
        "init_worker()\n"
        "class Slow:\n"
        "    def __del__(self):\n"
        "        signal.raise_signal(signal.SIGTERM)  # arrives inside the finalizer\n"
        "        print('finalizer done', flush=True)\n"
        "x = Slow(); del x; gc.collect()\n"
        "time.sleep(5)\n"
        "print('not reached', flush=True)\n"
    )
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 128 + signal.SIGTERM
    assert res.stdout == "finalizer done\n" and res.stderr == ""
