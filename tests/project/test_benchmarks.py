"""The throughput, solver-speed, protocol-speed and LQR-gap benchmark scripts run end to end on
tiny budgets."""

from benchmarks import lqr_gaps, protocol_speed, solver_speed, throughput


def test_throughput_rows(capsys):
    rows = throughput.main(
        ["--sizes", "1", "3", "--tasks", "ps_envs/CartPole-v0", "--min-seconds", "0.01"]
    )
    assert [r["n"] for r in rows] == [1, 3]
    assert all(r["native"] > 0 and r["sync"] > 0 and r["loop"] > 0 for r in rows)
    assert "native / sync" in capsys.readouterr().out


def test_throughput_skips_baselines_above_limit():
    (row,) = throughput.main(
        [
            "--sizes",
            "4",
            "--tasks",
            "ps_envs/LQR3-v0",
            "--min-seconds",
            "0.01",
            "--baseline-max-n",
            "2",
        ]
    )
    assert "sync" not in row and row["native"] > 0


def test_solver_speed_rows():
    rows = solver_speed.main(
        [
            "--tasks",
            "ps_envs/LQR3-v0",
            "--solvers",
            "DMD",
            "CMA-ES",
            "--episodes",
            "6",
            "--epochs",
            "2",
            "--loop-episodes",
            "2",
            "--repeats",
            "1",
        ]
    )
    assert [r["solver"] for r in rows] == ["DMD", "CMA-ES"]
    assert all(r["episode_s"] > 0 and r["loop_episode_s"] > 0 for r in rows)
    assert all(r["ratio"] == r["loop_episode_s"] / r["episode_s"] for r in rows)


def test_lqr_gaps_rejects_short_runs():
    import pytest

    with pytest.raises(SystemExit, match="^2$"):
        lqr_gaps.main(["--epochs", "5"])


def test_report_diff_reads_top_three_and_verdicts_of_both_report_forms():
    from benchmarks.report_diff import section

    def table(rows):
        head = "| rank | solver | final return (95% CI) | AUC |\n|---|---|---|---|\n"
        return head + "".join(
            f"| {i} | {s} | {v} [-1, 1] | 0 |\n" for i, (s, v) in enumerate(rows, 1)
        )

    old = (
        "# x\n\n## ps_envs/LQR3-v0\n\n"
        + table([("A", 1), ("B", 2), ("C", 3), ("D", 4)])
        + "\n## Claims\n\n### 1. One. **HOLDS**\n\ntext\n\n### 2. Two. **DOES NOT HOLD**\n"
    )
    new = (
        "# x\n\n## ps_envs/LQR3-v0\n\n"
        + table([("B", 0.5), ("A", 1), ("D", 2)])
        + "\n## Claims\n\n| claim | plain | other |\n|---|---|---|\n"
        "| 1. One. | HOLDS | HOLDS |\n| 2. Two. | HOLDS | DOES NOT HOLD |\n\n### Rules\n"
    )
    text = section(old, new)
    assert "| LQR3-v0 | A (1), B (2), C (3) | B (0.5), A (1), D (2) |" in text
    assert "| 1 | plain | HOLDS | HOLDS | no |" in text
    assert "| 2 | plain | DOES NOT HOLD | HOLDS | **yes** |" in text
    assert "| 2 | other | - | DOES NOT HOLD | - |" in text


def test_protocol_speed_worker_times_the_kernel_inside_the_protocol():
    out = protocol_speed.worker("ps_envs/PendulumFixed-v0", "DMD", 1, 1, kernel=True)
    assert 0 < out["dynamics"] and 0 < out["features"]
    assert out["dynamics"] + out["features"] < out["instrumented"]


def test_protocol_speed_table_of_one_task(capsys):
    (row,) = protocol_speed.main(
        ["--tasks", "ps_envs/LQR3-v0", "--seeds", "1", "--epochs", "1", "--repeats", "1"]
    )
    assert row["task"] == "ps_envs/LQR3-v0" and row["protocol"] > 0 and row["overhead"] > 1
    assert "| LQR3-v0 |" in capsys.readouterr().out
