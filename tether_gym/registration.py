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
import sys

__all__ = ["SCENARIOS", "register_envs", "register_on_gymnasium_import"]

#: registered id -> scenario name (``configs/scenarios/<name>.yaml``)
SCENARIOS: dict[str, str] = {
    "TetherGym/HaloStationkeeping-v1": "halo_stationkeeping",
    "TetherGym/HaloDeployment-v1": "halo_deployment",
    "TetherGym/HaloRetrieval-v1": "halo_retrieval",
    "TetherGym/L2StaticReconfiguration-v1": "l2_static_reconfiguration",
    "TetherGym/Formation-v1": "formation",
}


def register_envs() -> None:
    """Register every id with Gymnasium (idempotent)."""
    import gymnasium as gym

    for env_id, scenario in SCENARIOS.items():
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
