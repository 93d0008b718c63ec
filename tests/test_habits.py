"""The suite's own habits: `make test` tries the same examples on every machine and every run."""
import os
import subprocess
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(bool(os.environ.get("ESM_HEAVY")), reason="`make test-all` explores")
def test_make_test_runs_hypothesis_derandomized_without_a_database():
    assert settings.default.derandomize is True
    assert settings.default.database is None


def test_no_tracked_file_points_outside_the_clone():
    tracked = subprocess.run(["git", "ls-files", "-s"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode != 0:
        pytest.skip("not a git checkout")
    links = [line.split("\t", 1)[1] for line in tracked.stdout.splitlines() if line.startswith("120000")]
    outside = [p for p in links if not (ROOT / p).resolve().is_relative_to(ROOT)]
    assert outside == []
