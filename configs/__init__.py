"""The shipped scenario and training configs, installed as the package data ``tether_gym.configs``.

The repository keeps them at its top level (``configs/scenarios/*.yaml``,
``configs/train/*.yaml``); ``tether_gym/configs`` is a symbolic link to this directory, so a wheel
finds them with :mod:`importlib.resources` from any working directory
(:func:`tether_gym.resources.scenario_dir`, :func:`tether_gym.resources.train_config_dir`).
"""

if __name__ != "tether_gym.configs":  # imported as a top-level name from the repository root
    raise ImportError(
        f"{__name__!r} is the package tether_gym.configs (the repository's configs/ is linked into "
        f"tether_gym/); import tether_gym.configs instead")
