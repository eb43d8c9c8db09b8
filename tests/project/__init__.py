"""The project around the packages: docs examples, the benchmark scripts, the public surface."""
