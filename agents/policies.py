"""Policies by name: :func:`make_policy` turns a spec string into a policy for a scenario.

**Policies**: the paper's laws (``constant``, ``linear``, ``exponential``), ``classical``,
``zero`` (every action 0), ``random`` (uniform in [-1, 1]), the path of an SB3 ``.zip``; any
of them with keyword arguments, ``name:key=value,...``.  Two keywords apply to every policy:
``noise=STD`` adds Gaussian noise of that std to every action component, clipped to [-1, 1]
(:class:`~tether_gym.agents.simple.NoisyPolicy`; ``classical:noise=0.01``), and
``noise_seed=K`` (default 0) picks its stream.  The noise of ``random`` and ``noise=`` is
seeded per episode, from (K, the episode's reset seed): an evaluation regenerates bit for
bit, and a batch row draws what the scalar episode of the same seed draws.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from tether_gym.agents.base import SupportsPredict
from tether_gym.agents.laws import LAWS
from tether_gym.agents.simple import NoisyPolicy, RandomPolicy, ZeroPolicy
from tether_gym.envs.config import ScenarioConfig
from tether_gym.overrides import parse_assignments

__all__ = ["POLICY_NAMES", "make_policy"]

#: Policy names :func:`make_policy` knows (besides the path of an SB3 .zip).
POLICY_NAMES = (*LAWS, "classical", "zero", "random")


def _parse_kwargs(text: str, spec: str) -> dict[str, Any]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    try:
        return parse_assignments(items, f"policy {spec!r}: expected name:key=value[,...], got")
    except ValueError as exc:
        raise ValueError(str(exc)) from None


def _looks_like_path(name: str) -> bool:
    return name.endswith(".zip") or os.sep in name or "/" in name


def make_policy(spec: str | os.PathLike, cfg: ScenarioConfig) -> SupportsPredict:
    """The policy named by ``spec`` for scenario ``cfg``.

    Args:
        spec: ``"constant"``, ``"linear"``, ``"exponential"`` (:mod:`agents.laws`),
            ``"classical"`` (:class:`agents.classical.ClassicalController`), ``"zero"``,
            ``"random"``, or the path of an SB3 model ``.zip``
            (:meth:`agents.sb3_policy.SB3Policy.load`, with its sidecars); optionally with
            keyword arguments, ``"exponential:lead_fraction=1.0"``, ``"random:seed=3"``.
            ``noise=STD`` (and ``noise_seed=K``) wrap any of them in
            :class:`~tether_gym.agents.simple.NoisyPolicy`: ``"classical:noise=0.01"``,
            ``"model.zip:noise=0.1"``.
        cfg: the scenario the policy will act in.
    Raises:
        ValueError: unknown name (the message lists the allowed ones).
        FileNotFoundError: a ``.zip`` path that does not exist.
    """
    spec = str(spec)
    if Path(spec).is_file():
        name, args = spec, ""
    else:
        name, _, args = spec.partition(":")
    if name not in POLICY_NAMES and not _looks_like_path(name):
        raise ValueError(f"unknown policy {spec!r}: allowed {', '.join(POLICY_NAMES)} "
                         "(optionally name:key=value,...) or the path of an SB3 model .zip")
    kwargs = _parse_kwargs(args, spec)
    noise = kwargs.pop("noise", None)
    noise_seed = kwargs.pop("noise_seed", 0)
    base = _base_policy(name, kwargs, cfg)
    if noise is None:
        return base
    return NoisyPolicy(base, noise, seed=noise_seed)


def _base_policy(name: str, kwargs: dict[str, Any], cfg: ScenarioConfig) -> SupportsPredict:
    if cfg.goal.goal_enabled and name in (*LAWS, "classical"):
        # the goal-conditioned scenarios: the classical controller and the exponential law
        # generalised to any goal (agents.goal)
        from tether_gym.agents.goal import GoalController, GoalExponentialLaw

        if name == "classical":
            return GoalController(cfg, **kwargs)
        if name == "exponential":
            return GoalExponentialLaw(cfg, **kwargs)
        raise ValueError(f"policy {name!r} does not apply to the goal-conditioned scenario "
                         f"{cfg.name!r}: allowed exponential, classical, zero, random or an "
                         "SB3 model")
    if name in LAWS:
        return LAWS[name](cfg, **kwargs)
    if name == "zero":
        return ZeroPolicy(cfg, **kwargs)
    if name == "random":
        return RandomPolicy(cfg, **kwargs)
    if name == "classical":
        try:
            from tether_gym.agents.classical import ClassicalController
        except ModuleNotFoundError as exc:
            raise ValueError(f"policy 'classical' needs agents.classical, which cannot be "
                             f"imported ({exc})") from exc
        return ClassicalController(cfg, **kwargs)
    from tether_gym.agents.sb3_policy import SB3Policy

    if not Path(name).is_file():
        raise FileNotFoundError(f"policy file {name!r} does not exist: give one of "
                                f"{', '.join(POLICY_NAMES)} or the path of an SB3 model .zip")
    if kwargs:
        raise TypeError(f"an SB3 model takes no arguments but noise= and noise_seed=, got "
                        f"{', '.join(kwargs)}")
    return SB3Policy.load(name, cfg=cfg)
