"""Baseline agents of tether-gym and their evaluation.

- :mod:`agents.base`: the :class:`~agents.base.Policy` interface (SB3's ``predict``) and
  :func:`~agents.base.decode_observation` (observations back to SI units).
- :mod:`agents.laws`: the paper's open-loop length laws (constant, linear Eq. 26,
  exponential Eq. 27) through the env's actions.
- :mod:`agents.sb3_policy`: a trained SB3 model with its VecNormalize statistics and the
  residual mode.
- :mod:`agents.evaluate`: held-out-seed evaluation on the vector env (success is the env's
  ``info["is_success"]``), the results tables and the policy panel of every task
  (``python -m tether_gym.agents.evaluate --panel``).

Submodules are imported on demand, so ``import agents`` stays light.
"""

from __future__ import annotations

__all__ = ["base", "evaluate", "laws", "sb3_policy"]
