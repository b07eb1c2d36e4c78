"""The Gymnasium ids of tether-gym, and their registration.

``import tether_gym`` registers the ids without importing Gymnasium itself: if Gymnasium is
already imported the ids are registered at once; otherwise a one-shot import hook registers
them the moment Gymnasium is imported (so ``import tether_gym; import gymnasium as gym;
gym.make("TetherGym/HaloDeployment-v1")`` works, and ``import tether_gym.physics.eom`` stays
free of Gymnasium).  :mod:`tether_gym.envs` also registers them on import, and
``gym.make("tether_gym:TetherGym/...")`` imports the package first, as Gymnasium's
``module:id`` form does.  Registration is idempotent.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import os
import sys

from tether_gym.resources import scenario_dir

__all__ = ["GOAL_SCENARIOS", "PREVIEW_NAMESPACE", "PREVIEW_SCENARIOS", "SCENARIOS", "register_envs",
           "register_on_gymnasium_import", "resolve_env_id", "resolve_scenario", "scenario_names",
           "short_name", "task_stem"]

#: registered id -> scenario name (``configs/scenarios/<name>.yaml``)
SCENARIOS: dict[str, str] = {
    "TetherGym/HaloStationkeeping-v1": "halo_stationkeeping",
    "TetherGym/HaloDeployment-v1": "halo_deployment",
    "TetherGym/HaloRetrieval-v1": "halo_retrieval",
    "TetherGym/L2StaticReconfiguration-v1": "l2_static_reconfiguration",
    "TetherGym/Formation-v1": "formation",
    # HaloStationkeeping under a differential solar radiation pressure (not in the paper)
    "TetherGym/HaloStationkeepingSRP-v1": "halo_stationkeeping_srp",
}

#: The v2 tasks while they are in progress (configs/scenarios/*_v2.yaml): registered in a
#: namespace of their own, so that any library can make them from an id alone, while saying
#: that they may still change.  They move to ``TetherGym/<Task>-v2`` once their reward and
#: agents are final: an id there promises that its task stays as it is (and a ``TetherGym``
#: v2 makes Gymnasium call every v1 id out of date).
PREVIEW_NAMESPACE = "TetherGymPreview"
PREVIEW_SCENARIOS: dict[str, str] = {
    f"{PREVIEW_NAMESPACE}/HaloStationkeeping-v2": "halo_stationkeeping_v2",
    f"{PREVIEW_NAMESPACE}/HaloDeployment-v2": "halo_deployment_v2",
    f"{PREVIEW_NAMESPACE}/HaloRetrieval-v2": "halo_retrieval_v2",
    f"{PREVIEW_NAMESPACE}/L2StaticReconfiguration-v2": "l2_static_reconfiguration_v2",
    f"{PREVIEW_NAMESPACE}/HaloStationkeepingSRP-v2": "halo_stationkeeping_srp_v2",
}

#: The goal-conditioned tasks (configs/scenarios/halo_reconfiguration*.yaml, the goal
#: section): Gymnasium's goal dict observation for HER, and its flat form for on-policy
#: algorithms.  In the preview namespace until their agents are final.
GOAL_SCENARIOS: dict[str, str] = {
    f"{PREVIEW_NAMESPACE}/HaloReconfiguration-v1": "halo_reconfiguration",
    f"{PREVIEW_NAMESPACE}/HaloReconfigurationFlat-v1": "halo_reconfiguration_flat",
}


def scenario_names() -> list[str]:
    """Names of the shipped scenario files (``configs/scenarios/<name>.yaml``)."""
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def short_name(env_id: str) -> str:
    """``"TetherGym/HaloDeployment-v1"`` -> ``"HaloDeployment"`` (any namespace:
    ``"TetherGymPreview/HaloDeployment-v2"`` too)."""
    return env_id.rsplit("/", 1)[-1].rsplit("-v", 1)[0]


def task_stem(task: str) -> str:
    """``"HaloRetrieval"`` -> ``"halo_retrieval"`` (the shipped agents' file-name prefix)."""
    return "".join(f"_{c.lower()}" if c.isupper() else c for c in task).lstrip("_")


def _did_you_mean(s: str, names: list[str]) -> str:
    """`` (did you mean 'X'?)`` for the closest accepted spelling of ``s``, or ``""``."""
    import difflib

    spellings = {}
    for env_id in SCENARIOS:
        spellings[env_id.lower()] = env_id
        spellings[short_name(env_id).lower()] = short_name(env_id)
    spellings.update({n.lower(): n for n in names})
    key = s.lower()
    close = difflib.get_close_matches(key, list(spellings), n=1, cutoff=0.6)
    if not close:  # a prefix ("HaloDeploy") is close to a name only by its start: name it if
        # it is the only one it starts (among the spellings of one scenario)
        starts = {spellings[k] for k in spellings if k.startswith(key) and len(key) >= 4}
        targets = {resolve_scenario(n)[1] for n in starts if n in SCENARIOS
                   or n in names or f"TetherGym/{n}-v1" in SCENARIOS}
        close = [k for k in spellings if k.startswith(key)][:1] if len(targets) == 1 else []
    return f" (did you mean {spellings[close[0]]!r}?)" if close else ""


def resolve_scenario(name: str | os.PathLike) -> tuple[str | None, str]:
    """``(registered id or None, scenario name or YAML path)`` of a scenario given loosely:
    the one resolver of the package (every command's ``--scenario``).

    Accepted: a registered id (``"TetherGym/HaloDeployment-v1"``), its short name
    (``"HaloDeployment"`` or ``"HaloDeployment-v1"``), a shipped scenario name
    (``"halo_deployment"``) or the path of an existing YAML file.  A ``-v0`` id (the metadata
    of an agent trained on a v0 task) resolves to the task's ``-v1`` form, whose observation
    and action layouts extend v0's.  A ``ValueError`` lists what is allowed otherwise.
    """
    s = str(name)
    if s in SCENARIOS:
        return s, SCENARIOS[s]
    if s in PREVIEW_SCENARIOS:
        return s, PREVIEW_SCENARIOS[s]
    if s in GOAL_SCENARIOS:
        return s, GOAL_SCENARIOS[s]
    if s.startswith("TetherGym/") and s.endswith("-v0") and s[:-3] + "-v1" in SCENARIOS:
        return s[:-3] + "-v1", SCENARIOS[s[:-3] + "-v1"]
    for candidate in (f"TetherGym/{s}", f"TetherGym/{s}-v1"):
        if candidate in SCENARIOS:
            return candidate, SCENARIOS[candidate]
    ids = {v: k for k, v in {**GOAL_SCENARIOS, **PREVIEW_SCENARIOS, **SCENARIOS}.items()}
    names = scenario_names()
    if s in names:
        return ids.get(s), s
    if s.endswith((".yaml", ".yml")) and os.path.isfile(s):
        return None, s
    short = ", ".join(short_name(k) for k in SCENARIOS)
    raise ValueError(f"unknown scenario {s!r}{_did_you_mean(s, names)}: allowed {short} (short "
                     f"names), their ids "
                     f"({', '.join(SCENARIOS)}), scenario names ({', '.join(names)}) or the "
                     "path of an existing .yaml file")


def resolve_env_id(scenario: str) -> str:
    """The registered id of a scenario given as in :func:`resolve_scenario`; a ``ValueError``
    if it has none (a YAML path, or a shipped file without an id)."""
    env_id, name = resolve_scenario(scenario)
    if env_id is None:
        raise ValueError(f"scenario {scenario!r} has no registered id: allowed "
                         f"{', '.join(short_name(i) for i in SCENARIOS)} (short names), their "
                         f"ids ({', '.join(SCENARIOS)}) or scenario names "
                         f"({', '.join(SCENARIOS.values())})")
    return env_id


def register_envs() -> None:
    """Register every id with Gymnasium (idempotent)."""
    import gymnasium as gym

    for env_id, scenario in {**SCENARIOS, **PREVIEW_SCENARIOS, **GOAL_SCENARIOS}.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="tether_gym.envs.formation_env:TetherFormationEnv",
            vector_entry_point="tether_gym.envs.vector_env:TetherFormationVectorEnv",
            kwargs={"scenario": scenario},
            # the env truncates itself at the configured horizon (no TimeLimit), so that a
            # horizon_days override takes effect; env.spec.max_episode_steps states it
            max_episode_steps=None,
        )


class _RegisterAfterGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself: on the import of ``gymnasium`` it removes itself, lets the other
    finders find the module, and runs :func:`register_envs` right after the module body."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            register_envs()

        spec.loader.exec_module = exec_then_register
        return spec


def register_on_gymnasium_import() -> None:
    """Register now if Gymnasium is imported, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register_envs()
    elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterGymnasium())
