"""Where the package's data lives: scenario and training configs and the pretrained agents.

They are package data (``tether_gym.configs``, ``tether_gym.agents/pretrained``), found with
:mod:`importlib.resources`, so an installed wheel reads them from any working directory.  In a
checkout, ``pyproject.toml`` maps the repository's top-level ``configs/`` and ``agents/`` to
those packages, and the same functions return the repository's directories.

Wheels install unzipped, so each function returns a real directory (a :class:`~pathlib.Path`).
This module imports nothing of the package, so every layer may use it.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["pretrained_dir", "scenario_dir", "train_config_dir"]


def _package_dir(package: str) -> Path:
    path = Path(str(files(package)))
    if not path.is_dir():
        raise FileNotFoundError(f"the package data of {package!r} is not a directory ({path}): "
                                f"install tether-gym unzipped (pip installs wheels so)")
    return path


def scenario_dir() -> Path:
    """The shipped scenario YAML files (``configs/scenarios/`` in the repository)."""
    return _package_dir("tether_gym.configs") / "scenarios"


def train_config_dir() -> Path:
    """The shipped training YAML files (``configs/train/`` in the repository)."""
    return _package_dir("tether_gym.configs") / "train"


def pretrained_dir() -> Path:
    """The shipped agents (``agents/pretrained/`` in the repository)."""
    return _package_dir("tether_gym.agents") / "pretrained"
