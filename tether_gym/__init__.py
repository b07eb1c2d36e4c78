"""tether-gym: tethered satellite formations near the Sun-Earth L2 point.

``import tether_gym`` registers the Gymnasium ids ``TetherGym/*-v1`` (:mod:`tether_gym.envs`),
as soon as Gymnasium is imported (:mod:`tether_gym.registration`), so importing the physics
core, :mod:`tether_gym.physics`, does not import Gymnasium.  The subpackages load on first
use: ``tether_gym.envs``, ``tether_gym.physics``, ``tether_gym.agents`` (baselines and the
evaluator), ``tether_gym.training`` (SB3 training).
"""

import importlib

from tether_gym.registration import register_on_gymnasium_import

__version__ = "0.1.0"

_SUBPACKAGES = ("agents", "envs", "figures", "io", "physics", "replay", "reproduce",
                "resources", "training")

register_on_gymnasium_import()


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        return importlib.import_module(f"tether_gym.{name}")
    raise AttributeError(f"module 'tether_gym' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_SUBPACKAGES])
