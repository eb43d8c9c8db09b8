"""The examples of docs/extending.md run as they are shown (the page includes these files)."""

import os
import runpy

import pytest

from tests.paths import EXAMPLES, ROOT

FILES = sorted(str(p) for p in EXAMPLES.glob("*.py"))


def test_the_examples_are_there():
    names = {os.path.basename(p) for p in FILES}
    assert {"my_solver.py", "my_policy.py", "ars.py"} <= names


@pytest.mark.parametrize("path", FILES, ids=os.path.basename)
def test_an_example_runs(path, capsys):
    runpy.run_path(path, run_name="__main__")


def test_the_page_includes_every_example():
    page = (ROOT / "docs" / "extending.md").read_text()
    for path in FILES:
        assert f'--8<-- "docs/examples/{os.path.basename(path)}"' in page
