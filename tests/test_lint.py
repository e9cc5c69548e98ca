"""The code passes the project's linter (ruff, configured in pyproject.toml)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_passes():
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it comes with the [test] extra)")
    result = subprocess.run([ruff, "check", "haml", "games", "heuristics", "examples",
                             "benchmarks", "tests"], cwd=ROOT, capture_output=True, text=True)
    sys.stdout.write(result.stdout)
    assert result.returncode == 0, result.stdout + result.stderr
