"""The examples of docs/extending.md run as they are shown (the page includes these files)."""

import glob
import os
import runpy

import pytest

EXAMPLES = sorted(
    glob.glob(os.path.join(os.path.dirname(__file__), "..", "docs", "examples", "*.py"))
)


def test_the_examples_are_there():
    names = {os.path.basename(p) for p in EXAMPLES}
    assert {"my_solver.py", "my_policy.py", "ars.py"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=os.path.basename)
def test_an_example_runs(path, capsys):
    runpy.run_path(path, run_name="__main__")


def test_the_page_includes_every_example():
    page = open(os.path.join(os.path.dirname(__file__), "..", "docs", "extending.md")).read()
    for path in EXAMPLES:
        assert f'--8<-- "docs/examples/{os.path.basename(path)}"' in page
