"""Baseline agents of tether-gym and their evaluation.

- :mod:`tether_gym.agents.base`: the :class:`~tether_gym.agents.base.Policy` interface (SB3's
  ``predict``) and :func:`~tether_gym.agents.base.decode_observation` (observations back to SI
  units).
- :mod:`tether_gym.agents.laws`: the paper's open-loop length laws (constant, linear Eq. 26,
  exponential Eq. 27) through the env's actions.
- :mod:`tether_gym.agents.sb3_policy`: a trained SB3 model with its VecNormalize statistics and the
  residual mode.
- :mod:`tether_gym.agents.simple`: the ``zero`` and ``random`` policies and the action and
  observation noise wrappers, seeded per episode.
- :mod:`tether_gym.agents.policies`: :func:`~tether_gym.agents.policies.make_policy`, a policy
  from its spec (``exponential``, ``classical:noise=0.01``, the path of an SB3 ``.zip``).
- :mod:`tether_gym.agents.runner`: held-out-seed episodes on the vector env and their metrics
  (success is the env's ``info["is_success"]``).
- :mod:`tether_gym.agents.results`: the episode rows, the per-policy aggregates and the
  markdown and CSV tables.
- :mod:`tether_gym.agents.panel`: the policy panel of every task.
- :mod:`tether_gym.agents.readme`: the README tables between ``<!-- ... start/end -->`` markers.
- :mod:`tether_gym.agents.evaluate`: the ``tether-gym evaluate`` command (``tether-gym evaluate
  --panel`` for the panel); it re-exports the public names of the six modules above.

Submodules are imported on demand, so ``import tether_gym.agents`` stays light.
"""

from __future__ import annotations

if __name__ != "tether_gym.agents":  # imported as a top-level name from the repository root
    raise ImportError(
        f"{__name__!r} is the package tether_gym.agents (the repository's agents/ is linked into "
        f"tether_gym/); import tether_gym.agents instead")

__all__ = ["base", "evaluate", "laws", "panel", "policies", "readme", "results", "runner",
           "sb3_policy", "simple"]
