"""The leaderboard's command line as a user meets it: titles, wall times, presets, bad --out."""

import gzip
import json
import os
import shutil

import pytest

from benchmarks.leaderboard.data import store
from benchmarks.leaderboard.data.store import Results
from benchmarks.leaderboard.presets.registry import PRESETS
from benchmarks.leaderboard.run.cli import main
from tests.budgets import flags
from tests.paths import EXAMPLES
from tests.plans import first_plan

TINY = flags(tasks="LQR3", solvers="DMD", seeds=1, epochs=1, episodes=4, eval_episodes=2, jobs=1)


def test_a_rerun_keeps_each_invocations_wall_time_and_shows_the_total(tmp_path):
    out = tmp_path / "run"
    assert main(["--out", str(out), *TINY]) == 0
    assert main(["--out", str(out), *TINY, "--resume"]) == 0
    times = json.loads((out / store.RUN).read_text())["invocations"]
    assert len(times) == 2 and all(t >= 0 for t in times)
    header = (out / "leaderboard.md").read_text().splitlines()[3]
    # the header's time is this invocation's up to the report; run.json then records its whole
    # time (writing the report included), so the next header's total counts the report too
    shown = float(header.split("this invocation ")[1].split(" s up to this report")[0])
    assert shown <= times[1] + 0.05
    assert f"the run's total {sum(times[:1]) + shown:.1f} s over 2 invocations" in header
    assert json.loads((out / store.RUN).read_text())["earlier_invocations_unrecorded"] is False


def _killed(out, keep_invocations):
    """run.json as an invocation killed after storing runs leaves it: its time never added."""
    doc = json.loads((out / store.RUN).read_text())
    doc["invocations"] = doc["invocations"][:keep_invocations]
    if keep_invocations == 0:
        del doc["finished_runs"]  # as prepare_dir writes it when a run starts
    else:
        doc["finished_runs"] = 0  # the recorded invocation had finished nothing
    (out / store.RUN).write_text(json.dumps(doc))


@pytest.mark.slow
def test_an_invocation_killed_after_storing_runs_is_reported_missing(tmp_path):
    for keep in (0, 1):
        out = tmp_path / f"run{keep}"
        assert main(["--out", str(out), *TINY]) == 0
        _killed(out, keep)
        assert main(["--out", str(out), *TINY, "--resume"]) == 0
        doc = json.loads((out / store.RUN).read_text())
        assert doc["earlier_invocations_unrecorded"] is True and doc["finished_runs"] == 1
        assert len(doc["invocations"]) == keep + 1
        header = (out / "leaderboard.md").read_text().splitlines()[3]
        assert "(earlier ones were not recorded)" in header


def test_a_customised_run_says_so_in_its_title(tmp_path):
    out = tmp_path / "run"
    assert main(["--out", str(out), *TINY]) == 0
    title = (out / "leaderboard.md").read_text().splitlines()[0]
    expected = "--tasks, --solvers, --seeds, --epochs, --episodes, --eval-episodes"
    assert title == f"# Policy-search leaderboard: custom, from preset `quick` ({expected})"


def test_an_unknown_preset_lists_every_preset_of_the_registry(tmp_path, capsys):
    assert main(["--out", str(tmp_path / "x"), "--preset", "quik"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown preset 'quik'; allowed: ")
    assert all(repr(name) in err for name in PRESETS) and "'tuned'" in err and "'crn'" in err
    assert not (tmp_path / "x").exists()


def test_out_naming_a_file_is_exit_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "a-file"
    path.write_text("mine")
    for preset in ("quick", "tuned"):
        assert main(["--out", str(path), "--preset", preset, *TINY]) == 2
        err = capsys.readouterr().err
        assert err == f"error: --out {path} is a file, not a directory; choose another --out\n"
    assert path.read_text() == "mine"


def test_a_stop_before_any_finished_run_does_not_claim_stored_rows(tmp_path):
    from benchmarks.leaderboard.data.config import parse
    from benchmarks.leaderboard.data.table import load_table

    cfg = parse(["--out", str(tmp_path), *TINY])
    exp = first_plan(cfg, load_table(cfg.config))
    results = Results(str(tmp_path), exp, [])
    assert results.kept() == "no run had finished; nothing stored"
    (tmp_path / store.RESULTS).write_text('{"a": 1}\n')
    assert results.kept() == f"kept in {os.path.join(str(tmp_path), store.RESULTS)}"


def test_a_directory_holding_only_the_published_rows_rewrites_its_report(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["--out", str(out), *TINY]) == 0
    published = out / store.PUBLISHED
    with gzip.open(published, "rb") as f:
        runs = [json.loads(line) for line in f]
    assert len(runs) == 1 and runs[0]["epoch"] == [1]  # one line per run, fields over epochs
    copy = tmp_path / "published"
    copy.mkdir()
    shutil.copy(published, copy)
    capsys.readouterr()
    assert main(["--out", str(copy), *TINY, "--resume"]) == 0
    assert "all 1 runs finished already" in capsys.readouterr().out  # nothing ran
    assert (copy / "leaderboard.md").read_text().splitlines()[4:] == (
        (out / "leaderboard.md").read_text().splitlines()[4:]
    )  # the same report but for the header's run facts (wall time, packages and commit)
    assert (copy / store.PUBLISHED).read_bytes() == published.read_bytes()
    rows = store.read_rows(str(published))  # --compare reads a published directory too
    timings = ("wall_time", "job_wall_time")
    mine = [store.row_json(r) for r in rows]
    theirs = [store.row_json(r) for r in store.read_rows(str(out / store.RESULTS))]
    assert [{k: v for k, v in d.items() if k not in timings} for d in mine] == [
        {k: v for k, v in d.items() if k not in timings} for d in theirs
    ]  # exactly, but for the timings: to the millisecond
    for a, b in zip(mine, theirs, strict=True):
        assert all(abs(a[k] - b[k]) <= 5e-4 for k in timings)


def test_published_rows_of_one_line_per_row_still_read(tmp_path):
    """Files written before the one-line-per-run form (0.2.0's first ones) read as they were."""
    out = tmp_path / "run"
    assert main(["--out", str(out), *TINY]) == 0
    older = tmp_path / "older.jsonl.gz"
    with gzip.open(older, "wb") as f:
        f.write((out / store.RESULTS).read_bytes())
    assert [store.row_json(r) for r in store.read_rows(str(older))] == [
        store.row_json(r) for r in store.read_rows(str(out / store.RESULTS))
    ]


def test_extra_diagnostics_survive_publishing(tmp_path):
    spec = EXAMPLES / "ars.py"
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--solvers", "ARS", "--solver", f"{spec}:ARS"]
    assert main(argv) == 0
    (out / store.RESULTS).unlink()
    assert main([*argv, "--resume"]) == 0  # from the published rows only
    rows = store.read_rows(str(out / store.RESULTS))
    assert rows and all(set(r.record.extra) == {"sigma_r"} for r in rows)


def test_a_compare_directory_without_rows_exits_2_naming_both_files(tmp_path, capsys):
    missing = tmp_path / "none"
    assert main(["--out", str(tmp_path / "x"), *TINY, "--compare", str(missing)]) == 2
    assert capsys.readouterr().err == (
        f"error: --compare {missing}: no results.jsonl or results.jsonl.gz there "
        "(a leaderboard --out)\n"
    )
    assert not (tmp_path / "x").exists()


def test_first_seed_moves_the_final_seed_set_and_says_so(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--out", str(out), *TINY, "--seeds", "2", "--first-seed", "5"]
    assert main(argv) == 0
    doc = json.loads((out / store.RUN).read_text())
    assert doc["experiment"]["seeds"] == [5, 6]
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert sorted({r["seed"] for r in rows}) == [5, 6]
    assert "--first-seed" in (out / "leaderboard.md").read_text().splitlines()[0]
    assert main(["--out", str(tmp_path / "neg"), *TINY, "--first-seed", "-1"]) == 2
    assert "--first-seed must be >= 0, got -1" in capsys.readouterr().err


def test_confirm_tests_the_claims_on_a_second_seed_set_and_checks_it_first(tmp_path, capsys):
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(["--out", str(second), *TINY, "--first-seed", "100"]) == 0
    assert main(["--out", str(first), *TINY, "--confirm", str(second)]) == 0
    text = (first / "leaderboard.md").read_text()
    assert "| claim | verdict | verdict, confirmation seeds | verdict: confirmed? |" in text
    missing = tmp_path / "none"
    assert main(["--out", str(tmp_path / "x"), *TINY, "--confirm", str(missing)]) == 2
    assert capsys.readouterr().err.startswith(f"error: --confirm {missing}")
    assert not (tmp_path / "x").exists()  # refused before any run
