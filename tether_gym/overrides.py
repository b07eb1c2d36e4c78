"""``KEY=VALUE`` on the command line: the one parser of every ``--set`` / ``--env-override``.

The value is read as YAML (``horizon_days=20`` is a number, ``phi_deg=[80,100]`` a list,
``reel_governor=false`` a bool, an empty value None), so a flag takes what the YAML file does.
This module imports nothing of the package.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

import yaml

__all__ = ["parse_assignment", "parse_assignments", "yaml_number", "yaml_text"]


def parse_assignment(text: str, flag: str = "--set") -> tuple[str, Any]:
    """``"key=value"`` -> ``("key", yaml value)``; a ``ValueError`` naming ``flag`` otherwise."""
    key, sep, raw = str(text).partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"{flag} {text!r}: expected KEY=VALUE (e.g. horizon_days=100)")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ValueError(f"{flag} {text!r}: the value is not valid YAML: {exc}") from exc
    if isinstance(value, str) and _NUMBER.fullmatch(value):
        value = float(value)  # YAML 1.1 reads 2e-10 (no dot) as a string
    return key, value


#: a decimal number with an exponent and no dot, which YAML 1.1 leaves a string
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def parse_assignments(items: Iterable[str], flag: str = "--set") -> dict[str, Any]:
    """Several ``KEY=VALUE`` into a dict (a later key wins)."""
    return dict(parse_assignment(item, flag) for item in items)


def yaml_number(value: Any) -> Any:
    """YAML 1.1 reads ``1e-5`` (no dot) as a string: a numeric string is a float; anything
    else is returned as it is."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def yaml_text(value: Any) -> str:
    """``value`` as flow YAML that :func:`parse_assignment` reads back as itself (PyYAML
    writes 1e-07 as 1.0e-07, which YAML 1.1 reads as a number)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    return text.removesuffix("...").strip()
