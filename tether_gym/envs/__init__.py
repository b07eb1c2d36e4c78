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

from tether_gym.registration import SCENARIOS, register_envs

from .config import ConfigError, ScenarioConfig, load_scenario, scenario_names
from .formation_env import TetherFormationEnv

register_envs()

__all__ = ["ConfigError", "ScenarioConfig", "SCENARIOS", "TetherFormationEnv", "load_scenario",
           "register_envs", "scenario_names"]
