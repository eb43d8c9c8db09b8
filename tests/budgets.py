"""Tiny leaderboard budgets, written as command-line flags in one way.

Each test module keeps its own numbers: they differ on purpose (the rows a test counts, the
tuned preset's ``--tune-epochs``, a second task for a plug-in's ranking), so only the spelling
is shared here.
"""


def flags(*, quiet: bool = True, **budget: object) -> list[str]:
    """The leaderboard's flags for ``budget``, in the order given, then ``--quiet``.

    A keyword becomes its flag (``eval_episodes=4`` is ``--eval-episodes 4``); a list or tuple
    gives the flag several values (``tasks=["LQR3", "PendulumFixed"]``). Without ``quiet`` the
    run shows its progress bar.
    """
    out: list[str] = []
    for name, value in budget.items():
        values = value if isinstance(value, list | tuple) else [value]
        out += ["--" + name.replace("_", "-"), *map(str, values)]
    return [*out, "--quiet"] if quiet else out
