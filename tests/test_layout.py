"""The checkout's layout: every file is one importable module, and the import contracts hold
in a plain checkout (not only on an unpacked wheel)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


def test_agents_and_configs_are_one_package_each():
    """``tether_gym/agents`` and ``tether_gym/configs`` link to the top-level directories, so
    ``tether_gym.agents.base`` is the file ``agents/base.py``, and the top-level names refuse
    to import from the repository root (a second module object for the same file)."""
    assert (REPO / "tether_gym" / "agents").resolve() == (REPO / "agents").resolve()
    assert (REPO / "tether_gym" / "configs").resolve() == (REPO / "configs").resolve()
    import tether_gym.agents.base as base

    assert Path(base.__file__).resolve() == (REPO / "agents" / "base.py").resolve()
    for name in ("agents", "configs", "agents.base"):
        proc = subprocess.run([sys.executable, "-c", f"import {name}"], cwd=REPO, env=_env(),
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode != 0 and "ImportError" in proc.stderr, (name, proc.stderr)
        assert "import tether_gym." in proc.stderr  # the error says what to import instead


def test_import_contracts_hold_in_the_checkout():
    pytest.importorskip("importlinter")
    proc = subprocess.run([sys.executable, "-c", "from importlinter.cli import "
                           "lint_imports_command; lint_imports_command()"],
                          cwd=REPO, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "Contracts: 6 kept, 0 broken." in proc.stdout, proc.stdout[-4000:]
