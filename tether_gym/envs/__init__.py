"""Gymnasium environments of the tethered formation (registered on ``import tether_gym``).

==========================================  ===================================================
id                                          scenario file (``configs/scenarios/``)
==========================================  ===================================================
``TetherGym/HaloStationkeeping-v1``         ``halo_stationkeeping.yaml`` (Sec. IV.B)
``TetherGym/HaloDeployment-v1``             ``halo_deployment.yaml`` (Sec. IV.C, Fig. 11)
``TetherGym/HaloRetrieval-v1``              ``halo_retrieval.yaml`` (Sec. IV.C, Fig. 12)
``TetherGym/L2StaticReconfiguration-v1``    ``l2_static_reconfiguration.yaml`` (Sec. III)
``TetherGym/Formation-v1``                  ``formation.yaml`` (every key, defaults; pass
                                            ``config="my.yaml"`` or keywords)
==========================================  ===================================================
"""

from __future__ import annotations

import gymnasium as gym

from .config import ConfigError, ScenarioConfig, load_scenario, scenario_names
from .formation_env import TetherFormationEnv

#: registered id -> scenario name
SCENARIOS: dict[str, str] = {
    "TetherGym/HaloStationkeeping-v1": "halo_stationkeeping",
    "TetherGym/HaloDeployment-v1": "halo_deployment",
    "TetherGym/HaloRetrieval-v1": "halo_retrieval",
    "TetherGym/L2StaticReconfiguration-v1": "l2_static_reconfiguration",
    "TetherGym/Formation-v1": "formation",
}


def register_envs() -> None:
    """Register every id (idempotent)."""
    for env_id, scenario in SCENARIOS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="tether_gym.envs.formation_env:TetherFormationEnv",
            vector_entry_point="tether_gym.envs.vector_env:TetherFormationVectorEnv",
            kwargs={"scenario": scenario},
            # the env truncates itself at the configured horizon (no TimeLimit), so that a
            # horizon_days override takes effect
            max_episode_steps=None,
        )


register_envs()

__all__ = ["ConfigError", "ScenarioConfig", "SCENARIOS", "TetherFormationEnv", "load_scenario",
           "register_envs", "scenario_names"]
