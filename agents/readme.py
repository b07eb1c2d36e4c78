"""Generated tables in a README: the text between a pair of markers is replaced.

:func:`update_readme` replaces the text between ``<!-- eval:<scenario> start -->`` and
``<!-- eval:<scenario> end -->`` (``<scenario>`` the scenario name, e.g. ``halo_deployment``,
its short name ``HaloDeployment`` or its id: :func:`marker_keys`) with an evaluation's table;
:func:`update_readme_panel` replaces, for every task of the panel, the text between
``<!-- panel:<Task> start -->`` and ``<!-- panel:<Task> end -->``.  :func:`check_readme`
checks the file and its markers before a long run.  Every file is written atomically (a
temporary file in the same directory, then ``os.replace``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from tether_gym.agents.results import EvaluationResult
from tether_gym.io import atomic_write_text

__all__ = ["check_readme", "marker_keys", "replace_between_markers", "rewrite_between_markers",
           "update_readme",
           "update_readme_panel"]


def replace_between_markers(text: str, keys: Sequence[str], body: str, prefix: str = "eval"
                            ) -> str:
    """``text`` with the lines between ``<!-- PREFIX:KEY start -->`` and ``<!-- PREFIX:KEY end
    -->`` replaced by ``body``, KEY the first of ``keys`` whose markers are in the text."""
    for key in keys:
        start = r"<!--\s*" + re.escape(prefix) + ":" + re.escape(key)
        pattern = re.compile(r"(" + start + r"\s+start\s*-->)(.*?)(" + start + r"\s+end\s*-->)",
                             re.DOTALL)
        if pattern.search(text):
            return pattern.sub(lambda m: m.group(1) + "\n" + body.strip("\n") + "\n"
                               + m.group(3), text, count=1)
    expected = " or ".join(f"'<!-- {prefix}:{k} start -->' ... '<!-- {prefix}:{k} end -->'"
                           for k in keys)
    raise ValueError(f"markers not found: expected {expected}")


def rewrite_between_markers(path: str | os.PathLike, key: str, body: str, prefix: str) -> Path:
    """The file at ``path`` with :func:`replace_between_markers` applied for one key,
    written atomically; returns the path."""
    p = Path(path)
    return atomic_write_text(p, replace_between_markers(p.read_text(encoding="utf-8"), [key],
                                                        body, prefix=prefix))


def marker_keys(scenario: str, env_id: str | None) -> list[str]:
    """The names a README's eval markers may use: the scenario name, the short name, the id."""
    keys = [scenario]
    if env_id:
        keys += [env_id.removeprefix("TetherGym/").removesuffix("-v1"), env_id]
    return keys


def update_readme(path: str | os.PathLike, result: EvaluationResult, wide: bool = False
                  ) -> Path:
    """Replace the result's marked section of ``path`` with its markdown table (atomically)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--readme {str(path)!r} does not exist")
    keys = marker_keys(result.scenario, result.env_id)
    try:
        new = replace_between_markers(p.read_text(encoding="utf-8"), keys,
                                      result.to_markdown(wide=wide))
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return atomic_write_text(p, new)




def update_readme_panel(path: str | os.PathLike, results: Mapping[str, EvaluationResult],
                        prefix: str = "panel") -> Path:
    """Replace each task's ``<!-- PREFIX:<Task> start/end -->`` section of ``path`` with its
    compact table, in one atomic write (``prefix``: ``panel``, or ``panel_v2`` for the v2
    panel)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--readme {str(path)!r} does not exist")
    text = p.read_text(encoding="utf-8")
    try:
        for task, result in results.items():
            text = replace_between_markers(text, [task], result.to_markdown(), prefix=prefix)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return atomic_write_text(p, text)




def check_readme(readme: Path, prefix: str, keys_list: Sequence[Sequence[str]]) -> None:
    """Fail before a long run if the file or any marker is missing: ``keys_list`` holds, per
    section, the keys its ``<!-- PREFIX:KEY start/end -->`` markers may use."""
    if not readme.is_file():
        raise FileNotFoundError(f"--readme {str(readme)!r} does not exist")
    text = readme.read_text(encoding="utf-8")
    for keys in keys_list:
        try:
            replace_between_markers(text, keys, "", prefix=prefix)
        except ValueError as exc:
            raise ValueError(f"{readme}: {exc}") from None

