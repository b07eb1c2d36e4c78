"""The panel: the same policies on every task, in one compact table per task.

On each task of :data:`PANEL_TASKS`, :func:`panel_policies` gives ``zero``, ``random``, the
paper's law of the task (:data:`PAPER_LAW`), ``classical``, ``classical:noise=0.01``,
``classical:noise=0.1`` and the shipped agents trained for it (``agents/pretrained/``);
:func:`evaluate_panel` runs them over the held-out seeds 10000-10099 and
:func:`panel_markdown` renders the compact tables (policy, success, return, most common
failure, min tension, Delta-v), each under a ``### <Task>`` heading.  The README's panel
sections are replaced by :func:`~tether_gym.agents.readme.update_readme_panel`.

A panel runs one version of the tasks (:data:`PANEL_VERSIONS`): version 1 on
``TetherGym/<Task>-v1`` with the v1 agents, version 2 on ``TetherGymPreview/<Task>-v2`` with
the v2 agents (``<task>_v2_<algo>.zip``); :func:`panel_task_id` gives the id and
:func:`panel_marker_prefix` the README markers' prefix (``panel``, ``panel_v2``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from tether_gym.agents.results import EvaluationResult
from tether_gym.agents.runner import DEFAULT_SEED, evaluate
from tether_gym.registration import PREVIEW_NAMESPACE, task_stem
from tether_gym.resources import pretrained_dir

__all__ = ["PANEL_NOISE", "PANEL_TASKS", "PANEL_VERSIONS", "PAPER_LAW", "PRETRAINED_DIR",
           "evaluate_panel", "panel_marker_prefix", "panel_markdown", "panel_policies",
           "panel_task_id", "shipped_agents"]

#: The panel's tasks (short names of the registered ids), in table order.
PANEL_TASKS = ("HaloStationkeeping", "HaloDeployment", "HaloRetrieval",
               "L2StaticReconfiguration", "HaloStationkeepingSRP")

#: The paper's law that applies to each task (:mod:`agents.laws`).
PAPER_LAW = {"HaloStationkeeping": "constant", "HaloDeployment": "exponential",
             "HaloRetrieval": "exponential", "L2StaticReconfiguration": "linear",
             "HaloStationkeepingSRP": "constant"}

#: The task versions a panel can run.
PANEL_VERSIONS = (1, 2)

PRETRAINED_DIR = pretrained_dir()


def _check_version(version: int) -> None:
    if version not in PANEL_VERSIONS:
        raise ValueError(f"panel version = {version!r}: allowed "
                         f"{', '.join(map(str, PANEL_VERSIONS))}")


def _check(task: str, version: int) -> None:
    if task not in PAPER_LAW:
        raise ValueError(f"unknown panel task {task!r}: allowed {', '.join(PANEL_TASKS)}")
    _check_version(version)


def panel_task_id(task: str, version: int = 1) -> str:
    """The registered id the panel runs ``task`` on: ``TetherGym/<Task>-v1`` or
    ``TetherGymPreview/<Task>-v2``."""
    _check(task, version)
    return f"TetherGym/{task}-v1" if version == 1 else f"{PREVIEW_NAMESPACE}/{task}-v{version}"


def panel_marker_prefix(version: int = 1) -> str:
    """The prefix of the README markers of a version's panel: ``<!-- panel:<Task> start -->``
    for version 1, ``<!-- panel_v2:<Task> start -->`` for version 2."""
    _check_version(version)
    return "panel" if version == 1 else f"panel_v{version}"


def shipped_agents(task: str, version: int = 1) -> list[str]:
    """Stems of the agents shipped for ``task`` in ``agents/pretrained/``: from scratch
    ``<task>_<algo>.zip`` first, then the residuals on the classical controller
    ``<task>_<algo>_residual.zip`` (the PPO residuals trained on the v0 tasks).  With
    ``version`` 2, the agents of the task's v2, ``<task>_v2_<algo>.zip``."""
    import re

    stem = task_stem(task) + ("" if version == 1 else f"_v{version}")
    other = re.compile(rf"{re.escape(task_stem(task))}_v\d+_")
    stems = sorted(p.stem for p in PRETRAINED_DIR.glob(f"{stem}_*.zip")
                   if version != 1 or not other.match(p.stem))
    return sorted(stems, key=lambda s: (s.endswith("_residual"), s))

#: The noise levels of the noisy classical controller in the panel (std, action units).
PANEL_NOISE = (0.01, 0.1)


def panel_policies(task: str, version: int = 1) -> dict[str, str]:
    """``{label: make_policy spec}`` of the panel on ``task`` (a short name of
    :data:`PANEL_TASKS`): ``zero``, ``random``, the paper's law, ``classical``, the noisy
    controller at each :data:`PANEL_NOISE` and the agents shipped for the task's ``version``,
    if it has any (each labelled ``pretrained/<stem>``, independent of the working
    directory)."""
    _check(task, version)
    out = {"zero": "zero", "random": "random", PAPER_LAW[task]: PAPER_LAW[task],
           "classical": "classical"}
    for std in PANEL_NOISE:
        out[f"classical:noise={std:g}"] = f"classical:noise={std:g}"
    for stem in shipped_agents(task, version):
        out[f"pretrained/{stem}"] = str(PRETRAINED_DIR / f"{stem}.zip")
    return out


def evaluate_panel(tasks: Sequence[str] = PANEL_TASKS, n_episodes: int = 100,
                   seed: int = DEFAULT_SEED, *, version: int = 1,
                   policies: Callable[[str], Mapping[str, Any]] | None = None,
                   progress: Callable[[str], None] | None = None,
                   **overrides: Any) -> dict[str, EvaluationResult]:
    """The panel (``policies(task)``, default :func:`panel_policies` of ``version``) on each
    task's ``version`` (:func:`panel_task_id`)."""
    for task in tasks:
        _check(task, version)
    out = {}
    for task in tasks:
        chosen = policies(task) if policies is not None else panel_policies(task, version)
        scenario = task if version == 1 else panel_task_id(task, version)
        out[task] = evaluate(dict(chosen), scenario, n_episodes, seed, progress=progress,
                             **overrides)
    return out


def panel_markdown(results: Mapping[str, EvaluationResult]) -> str:
    """Every task's compact table, each under a ``### <Task>`` heading."""
    return "\n".join(f"### {task}\n\n{r.to_markdown()}" for task, r in results.items())


