"""benchmarks.leaderboard: tiny in-process runs, kill and resume, Dask, config checks, claims.

Signals, reruns and resume messages: tests/leaderboard/test_leaderboard_robustness.py.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from benchmarks.leaderboard.analysis import stats
from benchmarks.leaderboard.data import store, table
from benchmarks.leaderboard.data.model import Label
from benchmarks.leaderboard.run.cli import main
from ps_solvers.protocol import ITERATIONS_PER_EPOCH
from tests.budgets import flags
from tests.paths import ROOT
from tests.rowkit import as_rows, read_dicts, untimed_rows

BENCH = ROOT / "benchmarks"

TINY = flags(episodes=5, eval_episodes=5, epochs=2)


def test_tiny_run_writes_results_tables_and_plots(tmp_path):
    out = str(tmp_path / "run")
    argv = ["--out", out, "--tasks", "LQR3", "PendulumFixed", "--solvers", "DMD", "ADMD-1"]
    assert main([*argv, "--seeds", "2", "--jobs", "1", *TINY]) == 0
    rows = untimed_rows(out)
    assert len(rows) == 2 * 2 * 2 * 2  # tasks x solvers x seeds x epochs
    assert {r["epoch"] for r in rows} == {1, 2}
    for name in ("leaderboard.md", "LQR3-v0.png", "PendulumFixed-v0.png", "overview.png"):
        assert os.path.getsize(os.path.join(out, name)) > 0
    text = Path(out, "leaderboard.md").read_text()
    assert "## Claims" in text and "final gap" in text and "git commit" in text
    verdicts = [line.split("**")[1] for line in text.splitlines() if line.startswith("### ")]
    assert verdicts == ["not tested (fewer than 10 seeds)"] + ["not tested (missing results)"] * 4
    run = json.loads(Path(out, store.RUN).read_text())
    assert run["experiment"]["iterations_per_epoch"] == ITERATIONS_PER_EPOCH  # the one home
    assert all(r["episodes"] == r["epoch"] * ITERATIONS_PER_EPOCH * 5 for r in rows)  # the runner's
    hp = {(r["task"], r["label"]): r["hp"] for r in run["experiment"]["runs"]}
    assert hp[("ps_envs/PendulumFixed-v0", "DMD")]["eta"] == 0.01  # the table's value
    assert hp[("ps_envs/LQR3-v0", "ADMD-1")]["v"] == 3.0
    # ranking: final returns in decreasing order; on LQR the final gaps in increasing order
    for task, order in (("PendulumFixed-v0", True), ("LQR3-v0", False)):
        section = text.split(f"## ps_envs/{task}")[1].split("##")[0]
        ranked = [line for line in section.splitlines() if line[:3] in ("| 1", "| 2")]
        values = [float(line.split("|")[3].split("[")[0]) for line in ranked]
        assert len(values) == 2
        assert values == sorted(values, reverse=order)
    assert "| rank | solver | final gap, geometric mean (95% CI) | final gap, mean |" in text


@pytest.mark.slow
def test_kill_and_resume_equals_uninterrupted_run(tmp_path):
    args = ["--tasks", "LQR3", "PendulumFixed", "--solvers", "DMD", "REPS", "--seeds", "4"]
    args += ["--seeds-per-job", "1", "--jobs", "1", "--episodes", "20", "--eval-episodes", "20"]
    args += ["--epochs", "2", "--quiet"]
    ref, killed = str(tmp_path / "ref"), str(tmp_path / "killed")
    assert main(["--out", ref, *args]) == 0
    total = len(untimed_rows(ref))
    command = [sys.executable, "-m", "benchmarks.leaderboard", "--out", killed, *args]
    proc = subprocess.Popen(command, cwd=ROOT)
    results = Path(killed, store.RESULTS)
    deadline = time.monotonic() + 60
    while not (results.exists() and results.stat().st_size > 0) and time.monotonic() < deadline:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert 0 < len(untimed_rows(killed)) < total  # really interrupted
    with open(results, "a") as f:
        f.write('{"task": "ps_envs/LQR3-v0", "lab')  # a torn last line, as from a kill mid-write
    assert main(["--out", killed, *args]) == 2  # no --resume: refused
    assert main(["--out", killed, "--resume", *args]) == 0
    assert untimed_rows(killed) == untimed_rows(ref)


CLUSTER = """
import importlib.util, sys
from distributed import LocalCluster

if __name__ == "__main__":
    assert importlib.util.find_spec("benchmarks") is None  # like a worker on another machine
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        print(cluster.scheduler_address, flush=True)
        sys.stdin.read()  # until the test closes stdin
"""


@pytest.fixture
def cluster_without_benchmarks(tmp_path):
    """The address of a Dask cluster whose scheduler and worker cannot import benchmarks/."""
    pytest.importorskip("distributed")
    folder = tmp_path / "cluster"
    folder.mkdir()
    (folder / "cluster.py").write_text(CLUSTER)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.Popen(
        [sys.executable, "cluster.py"],
        cwd=folder,
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://"), "the cluster did not start"
        yield address
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)


@pytest.mark.slow
def test_dask_and_process_pool_equal_in_process(tmp_path, cluster_without_benchmarks):
    args = ["--tasks", "LQR3", "--solvers", "DMD", "ADMD-1", "--seeds", "3", "--seeds-per-job"]
    args += ["2", *TINY]
    assert main(["--out", str(tmp_path / "one"), "--jobs", "1", *args]) == 0
    assert main(["--out", str(tmp_path / "two"), "--jobs", "2", *args]) == 0
    sched = ["--scheduler", cluster_without_benchmarks]
    assert main(["--out", str(tmp_path / "dask"), *sched, *args]) == 0  # jobs sent by value
    reference = untimed_rows(tmp_path / "one")
    assert len(reference) == 1 * 2 * 3 * 2
    assert untimed_rows(tmp_path / "two") == reference
    assert untimed_rows(tmp_path / "dask") == reference


@pytest.mark.slow
def test_dask_with_one_seed_per_job_equals_one_batch(tmp_path, cluster_without_benchmarks):
    """A seed's rows do not depend on the seeds batched with it (LQR3: a random start)."""
    args = ["--tasks", "LQR3", "--solvers", "CMA-ES", "--seeds", "3", *TINY]
    sched = ["--scheduler", cluster_without_benchmarks, "--seeds-per-job", "1"]
    assert main(["--out", str(tmp_path / "one"), "--jobs", "1", "--seeds-per-job", "3", *args]) == 0
    assert main(["--out", str(tmp_path / "dask"), *sched, *args]) == 0
    assert untimed_rows(tmp_path / "dask") == untimed_rows(tmp_path / "one")


def test_refuses_existing_results_and_other_configurations(tmp_path, capsys):
    out = str(tmp_path / "run")
    args = ["--out", out, "--tasks", "LQR3", "--solvers", "DMD", "--seeds", "2", "--jobs", "1"]
    assert main([*args, *TINY]) == 0
    before = Path(out, store.RESULTS).read_bytes()
    assert main([*args, *TINY]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main([*args, *TINY, "--resume", "--seeds", "3"]) == 2
    assert "different configuration" in capsys.readouterr().err
    assert Path(out, store.RESULTS).read_bytes() == before
    assert main([*args, *TINY, "--resume"]) == 0  # all done: nothing re-run
    assert Path(out, store.RESULTS).read_bytes() == before


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--tasks", "LQR4"], "unknown task 'LQR4'"),
        (["--solvers", "SGD"], "unknown solver 'SGD'"),
        (["--preset", "huge"], "unknown preset 'huge'"),
        (["--epochs", "0"], "epochs must be >= 1"),
        (["--jobs", "0"], "jobs must be >= 1"),
        (["--seeds", "two"], "Error parsing --seeds"),
        ([], "Missing from python -m benchmarks.leaderboard"),
    ],
)
def test_cli_rejects_unknown_names(tmp_path, capsys, argv, message):
    out = [] if not argv else ["--out", str(tmp_path / "x")]
    assert main([*out, *argv, "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def _edited_table(tmp_path, edit):
    doc = json.loads((BENCH / "hyperparameters.json").read_text())
    edit(doc)
    path = tmp_path / "hp.json"
    path.write_text(json.dumps(doc))
    return str(path)


PF = "ps_envs/PendulumFixed-v0"


@pytest.mark.parametrize(
    ("edit", "error", "message"),
    [
        (lambda d: d.update(extra=1), ValueError, "unknown key(s) ['extra']"),
        (lambda d: d["tasks"].update({"ps_envs/Foo-v0": {}}), ValueError, "unknown task"),
        (lambda d: d["tasks"][PF].update(SGD={}), ValueError, "unknown solver 'SGD'"),
        (lambda d: d["tasks"][PF]["DMD"].update(why=1), ValueError, "unknown key(s) ['why']"),
        (lambda d: d["tasks"][PF]["DMD"]["values"].update(lr=1), ValueError, "'lr' for DMD"),
        (lambda d: d["tasks"][PF]["DMD"]["values"].update(eta="0.1"), TypeError, "eta: '0.1'"),
        (lambda d: d["tasks"][PF]["ADMD-1"]["values"].update(restart=5.5), TypeError, "restart"),
        (lambda d: d["tasks"][PF]["ADMD-1"]["values"].update(v=True), TypeError, "v: True"),
        (lambda d: d["tasks"][PF]["REPS"]["values"].update(epsilon=None), TypeError, "epsilon"),
        (lambda d: d["tasks"][PF]["PGPE"].pop("source"), TypeError, "'source'"),
    ],
)
def test_config_file_validation(tmp_path, capsys, edit, error, message):
    path = _edited_table(tmp_path, edit)
    with pytest.raises(error, match=None) as info:
        table.load_table(path)
    assert message in str(info.value)
    argv = ["--out", str(tmp_path / "x"), "--config", path, "--quiet"]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_config_file_takes_pycma_options(tmp_path):
    def edit(d):
        d["tasks"][PF]["CMA-ES"]["values"]["options"] = {"CMA_diagonal": True}

    cells = table.load_table(_edited_table(tmp_path, edit)).doc["tasks"][PF]
    assert cells["CMA-ES"]["values"]["options"] == {"CMA_diagonal": True}
    bad = _edited_table(tmp_path, lambda d: d["tasks"][PF]["CMA-ES"]["values"].update(options=[1]))
    with pytest.raises(TypeError, match="options"):
        table.load_table(bad)


def test_config_file_holds_the_issue_table():
    tasks = table.load_table(str(BENCH / "hyperparameters.json")).doc["tasks"]
    assert len(tasks) == 8 and all(len(cells) == 6 for cells in tasks.values())
    assert tasks["ps_envs/CartPole-v0"]["ADMD-2"]["values"] == {
        "eta": 20.0, "v": 30.0, "gamma": 1.0, "restart": 50}  # fmt: skip
    assert tasks["ps_envs/Segway-v0"]["ADMD-2"]["values"]["restart"] is None
    assert tasks["ps_envs/ShipSteering-v0"]["REPS"]["values"] == {"epsilon": 4.0}
    assert tasks["ps_envs/Pendulum-v0"]["DMD"]["values"] == {"eta": 0.001}
    blank = {
        (t, s) for t, c in tasks.items() for s in ("REPS", "PGPE") if c[s]["source"] != "thesis"
    }
    short = {"Segway", "LQR3", "LQR5", "LQR7", "CartPole"}
    assert blank == {(f"ps_envs/{n}-v0", s) for n in short for s in ("REPS", "PGPE")}
    assert all(c["CMA-ES"]["source"] == "pycma defaults" for c in tasks.values())


def test_sweep_writes_choice_and_results(tmp_path):
    config = str(tmp_path / "hp.json")
    shutil.copy(BENCH / "hyperparameters.json", config)
    argv = ["--sweep", "--tasks", "LQR3", "--seeds", "2", "--epochs", "1", "--jobs", "1"]
    argv += ["--episodes", "5", "--eval-episodes", "5", "--quiet", "--config", config]
    before_run = Path(config).read_bytes()
    assert main([*argv, "--out", str(tmp_path / "sweep")]) == 0
    assert Path(config).read_bytes() == before_run  # the table in use is not changed
    tasks = table.load_table(str(tmp_path / "sweep" / "hyperparameters.json")).doc["tasks"]
    rows = read_dicts(tmp_path / "sweep" / store.RESULTS)
    for solver, name, grid in (("REPS", "epsilon", 4), ("PGPE", "eta", 3)):
        cell = tasks["ps_envs/LQR3-v0"][solver]
        assert cell["source"] == "sweep" and len(cell["sweep"]["results"]) == grid
        # the tuned preset's rule: on LQR the mean over seeds (1 epoch) of -log10 exact gap
        for res in cell["sweep"]["results"]:
            label = f"{solver}[{name}={res['values'][name]:g}]"
            gaps = [r["gap"] for r in rows if r["label"] == label]
            assert len(gaps) == 2 and res["score"] == pytest.approx(-np.mean(np.log10(gaps)))
        best = max(cell["sweep"]["results"], key=lambda r: r["score"])
        assert cell["values"][name] == best["values"][name]
        assert cell["sweep"]["criterion"].startswith("mean over epochs of the mean over seeds")
    before = table.load_table(str(BENCH / "hyperparameters.json")).doc["tasks"]
    assert tasks["ps_envs/LQR5-v0"] == before["ps_envs/LQR5-v0"]  # not swept: unchanged


# ---- task tables on synthetic results ---------------------------------------------------------

NOISE = np.array([0.3, -0.2, 0.5, -0.4, 0.1, -0.3, 0.2, -0.2, 0.4, -0.4])  # 10 seeds: tested


def _synthetic(finals, gaps):
    """Rows with 2 epochs: eval_return 0 at epoch 1, finals[(task, label)] + NOISE at epoch 2."""
    rows = []
    for (task, label), level in finals.items():
        for seed, x in enumerate(level + NOISE):
            gap = gaps.get((task, label))
            for epoch, value in ((1, 0.0), (2, float(x))):
                g = None if gap is None else gap + 0.01 * NOISE[seed]
                row = {"task": task, "label": label, "seed": seed, "epoch": epoch}
                rows.append({**row, "eval_return": value, "mean_return": value, "gap": g,
                             "mean_discounted": value})  # fmt: skip
    return as_rows(rows)


def test_task_table_metrics_on_a_hand_made_curve():
    rows = _synthetic({(PF, "A"): 10.0, (PF, "B"): 5.0}, {})  # ranked by the mean policy
    ranked = stats.task_table(stats.final_stats(rows), PF)
    assert [str(r.label) for r in ranked] == ["A", "B"]
    a, b = ranked
    assert a.final.mean == pytest.approx(10.0)  # NOISE sums to 0
    assert a.policy.mean == pytest.approx(10.0)
    assert 10 + NOISE.min() <= a.final.lo < 10 < a.final.hi <= 10 + NOISE.max()
    # the sweep's record keeps the Student-t half-width: t_{0.975,9} = 2.2622, sd of NOISE
    summary = stats.final_stats(rows)[(PF, Label("A"))].summary()
    assert summary["final_ci95"] == pytest.approx(
        2.2622 * np.std(NOISE, ddof=1) / np.sqrt(10), rel=1e-4
    )
    assert a.auc == pytest.approx(5.0) and b.auc == pytest.approx(2.5)
