"""Baseline agents of tether-gym and their evaluation.

- :mod:`tether_gym.agents.base`: the :class:`~tether_gym.agents.base.Policy` interface (SB3's ``predict``) and
  :func:`~tether_gym.agents.base.decode_observation` (observations back to SI units).
- :mod:`tether_gym.agents.laws`: the paper's open-loop length laws (constant, linear Eq. 26,
  exponential Eq. 27) through the env's actions.
- :mod:`tether_gym.agents.sb3_policy`: a trained SB3 model with its VecNormalize statistics and the
  residual mode.
- :mod:`tether_gym.agents.evaluate`: held-out-seed evaluation on the vector env (success is the env's
  ``info["is_success"]``), the results tables and the policy panel of every task
  (``python -m tether_gym.agents.evaluate --panel``).

Submodules are imported on demand, so ``import tether_gym.agents`` stays light.
"""

from __future__ import annotations

if __name__ != "tether_gym.agents":  # imported as a top-level name from the repository root
    raise ImportError(
        f"{__name__!r} is the package tether_gym.agents (the repository's agents/ is linked into "
        f"tether_gym/); import tether_gym.agents instead")

__all__ = ["base", "evaluate", "laws", "sb3_policy"]
