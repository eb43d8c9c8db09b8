"""Where a plug-in comes from (run.json, the header); Nevergrad's optimizers as solvers."""

import hashlib
import json
import shutil
from importlib import metadata

import numpy as np
import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.data.provenance import plugin_origin
from benchmarks.leaderboard.run.cli import main
from ps_solvers import optimize
from ps_solvers.plugins import load_solver
from tests.budgets import flags
from tests.paths import PLUGINS as FILE  # tests/plugin_solvers.py

TINY = flags(tasks="LQR3", solvers="DMD", seeds=2, epochs=2, episodes=6, eval_episodes=3, jobs=1)


def _sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def test_a_plugin_files_hash_and_imported_packages_are_in_run_json_and_the_header(tmp_path):
    out = tmp_path / "run"
    assert main(["--out", str(out), *TINY, "--solver", f"{FILE}:Hill"]) == 0
    origin = json.loads((out / store.RUN).read_text())["plugins"][f"{FILE}:Hill"]
    assert origin["file"] == FILE and origin["sha256"] == _sha(FILE)
    # plugin_solvers.py imports numpy (and the standard library, which is left out)
    assert origin["packages"] == {"numpy": metadata.version("numpy")}
    header = (out / "leaderboard.md").read_text().split("\n\n")[1]
    assert f"- plug-in `{FILE}:Hill` (sha256 {_sha(FILE)[:12]}; numpy " in header


def test_a_module_plugin_records_its_module_and_file_hash():
    from tests import plugin_solvers

    origin = plugin_origin("tests.plugin_solvers:Hill")
    assert origin["module"] == "tests.plugin_solvers"
    assert origin["sha256"] == _sha(plugin_solvers.__file__)


def test_resume_refuses_a_plugin_file_changed_since_its_rows(tmp_path, capsys):
    mine = tmp_path / "mine.py"
    shutil.copy(FILE, mine)
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--solver", f"{mine}:Hill"]
    assert main(argv) == 0
    before = (out / store.PUBLISHED).read_bytes()
    mine.write_text(mine.read_text() + "\n# edited\n")
    assert main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err
    assert "its file changed since" in err and "restore it or use another --out" in err
    assert (out / store.PUBLISHED).read_bytes() == before


ng = pytest.importorskip("nevergrad", reason="nevergrad is not installed (extra [nevergrad])")


def test_nevergrad_optimizer_runs_through_optimize_and_reproduces_its_seed():
    solver = load_solver("nevergrad:TBPSA")
    assert solver.name == "NG-TBPSA"
    kw = dict(seed=3, epochs=2, episodes=8, eval_episodes=4)
    a = optimize(solver, "ps_envs/LQR3-v0", **kw)
    b = optimize(solver, "ps_envs/LQR3-v0", **kw)
    assert a.episodes == 2 * 2 * 8 and len(a.history) == 2
    assert np.array_equal(a.mean, b.mean)
    assert [r.eval_return for r in a.history] == [r.eval_return for r in b.history]
    c = optimize(solver, "ps_envs/LQR3-v0", **{**kw, "seed": 4})
    assert [r.eval_return for r in a.history] != [r.eval_return for r in c.history]


def test_nevergrad_ask_tell_is_nevergrads_own_loop_on_the_negated_returns():
    """The adapter's ask/tell equals driving Nevergrad by hand with the same RandomState."""
    from ps_solvers.nevergrad_adapter import Nevergrad

    solver, dim, n = Nevergrad("TBPSA"), 4, 10
    rng = np.random.default_rng(7)
    state = solver.init(dim, population=n, budget=3 * n)
    seed = int(np.random.default_rng(7).integers(2**32, dtype=np.uint64))
    space = ng.p.Array(init=np.zeros(dim)).set_mutation(sigma=np.sqrt(0.05))
    space.random_state = np.random.RandomState(seed)
    hand = ng.optimizers.registry["TBPSA"](parametrization=space, budget=3 * n, num_workers=n)

    def f(x):
        return -float(np.sum((x - 0.5) ** 2))  # a return: maximized

    for _ in range(3):
        xs = solver.ask(state, rng, n)
        state = solver.tell(state, xs, np.array([f(x) for x in xs]))
        cands = [hand.ask() for _ in range(n)]
        assert np.array_equal(xs, np.array([c.value for c in cands]))
        for c in cands:
            hand.tell(c, -f(c.value))
    assert np.array_equal(solver.mean(state), hand.recommend().value)
    # sample is the last population told (cyclically) and leaves the optimizer as it was
    np.testing.assert_array_equal(solver.sample(state, np.random.default_rng(0), 5), xs[:5])
    np.testing.assert_array_equal(solver.sample(state, np.random.default_rng(0), 12)[10:], xs[:2])
    assert np.array_equal(solver.ask(state, rng, n)[0], hand.ask().value)


def test_nevergrad_bad_input_is_refused_with_what_is_allowed():
    with pytest.raises(ValueError, match=r"nevergrad:TBPAS: not an optimizer .*close names: TBPSA"):
        load_solver("nevergrad:TBPAS")
    from ps_solvers.nevergrad_adapter import Nevergrad, NevergradParams

    with pytest.raises(ValueError, match="sigma0 must be a finite number > 0"):
        NevergradParams("TBPSA", sigma0=0.0)
    solver, rng = Nevergrad("TBPSA"), np.random.default_rng(0)
    state = solver.init(3, population=4, budget=8)
    xs = solver.ask(state, rng, 4)
    with pytest.raises(ValueError, match="tell takes the 4 candidates of the last ask"):
        solver.tell(state, xs[:2], np.zeros(2))
    with pytest.raises(ValueError, match="unchanged"):
        solver.tell(state, xs + 1.0, np.zeros(4))
    with pytest.raises(ValueError, match="finite returns"):
        solver.tell(state, xs, np.array([0.0, np.nan, 0.0, 0.0]))


def test_nevergrad_on_the_leaderboard_with_set_and_provenance(tmp_path):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--solver", "nevergrad:DiagonalCMA", "--set", "sigma0=0.5"]
    assert main(argv) == 0
    run = json.loads((out / store.RUN).read_text())
    entries = [e for e in run["experiment"]["runs"] if e.get("source")]
    assert [e["label"] for e in entries] == ["NG-DiagonalCMA[sigma0=0.5]"]
    assert entries[0]["hp"] == {"optimizer": "DiagonalCMA", "sigma0": 0.5}
    assert run["plugins"]["nevergrad:DiagonalCMA"]["packages"] == {
        "nevergrad": metadata.version("nevergrad")
    }
    assert "| NG-DiagonalCMA[sigma0=0.5] |" in (out / "leaderboard.md").read_text()
