"""``python -m benchmarks.leaderboard``: the command-line entry point (see :mod:`.cli`)."""

import sys

from benchmarks.leaderboard.run.threads import one_thread_per_process

one_thread_per_process()  # before numpy loads; spawned workers inherit the environment

from benchmarks.leaderboard.run.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
