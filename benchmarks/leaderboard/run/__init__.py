"""The entry point and running: the CLI, job execution, plug-in solvers, signals, worker threads."""
