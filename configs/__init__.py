"""The shipped scenario and training configs, installed as the package data ``tether_gym.configs``.

The repository keeps them at its top level (``configs/scenarios/*.yaml``,
``configs/train/*.yaml``); ``pyproject.toml`` maps this directory into the package, so a wheel
finds them with :mod:`importlib.resources` from any working directory
(:func:`tether_gym.resources.scenario_dir`, :func:`tether_gym.resources.train_config_dir`).
"""
