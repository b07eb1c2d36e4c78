"""tether-gym: tethered satellite formations near the Sun-Earth L2 point.

``import tether_gym`` registers the Gymnasium ids ``TetherGym/*-v1`` (see
:mod:`tether_gym.envs`); the physics core is :mod:`tether_gym.physics`.
"""

from tether_gym import envs as envs  # noqa: F401  (registers the environments)

__version__ = "0.1.0"
