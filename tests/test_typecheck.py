"""Static typing that CI enforces: ``mypy`` (config in pyproject ``[tool.mypy]``) is clean.

Cold (no ``.mypy_cache``) the run takes about 25 s on 2 cores, warm well under 1 s.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # only with a cold cache (fresh checkout); warm it is < 1 s
def test_mypy_clean():
    pytest.importorskip("mypy", reason="mypy is not installed: install the [dev] extra")
    r = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"mypy exit code {r.returncode}:\n{r.stdout}{r.stderr}"
