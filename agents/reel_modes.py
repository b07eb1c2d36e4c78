"""Reel actions in the formation's modes: a common reel and damped-down differential reels.

A schedule that reels every tether alike (the paper's laws, every shipped task) asks for one
number per step, the common reel rate; a difference between the tethers' reels turns them
against each other (theta_i'' = -2 (l_i'/l_i)(theta_i' + 1) + ..., the Coriolis term of
each tether's own reel) and breaks the spacing the success criterion checks.  With one action
per tether, half the variance of independent exploration noise is differential.  On
L2StaticReconfiguration the from-scratch PPO agent that came within 1 km of the 50 km
waypoint (``results/scouting/s13/``, 1e7 steps) lost the spacing on every validation episode
(worst errors 103 deg at the median episode, 122 deg at worst, against the 20 deg tolerance)
and ended with unequal tethers (3.3 and 9.8 km against 10 km each).  The task needs no
differential reeling: the classical controller keeps the spacing error at 3.4 deg at worst
with its differential damper switched off, the same as with it and as zero action (the
initial condition's own scatter; ``results/scouting/s14/l2_spacing_anatomy.py``).  Later
(``results/scouting/s16/l2_noise_spacing.md``) the spacing loss of those runs was traced to
the rate-change map they trained through: its random walk of the rates loses the spacing under
zero-mean noise even with common reels, while through the env's rate commands independent
noise on each reel keeps it within 6.4 deg.  The modes still help a policy keep its reels
together: with rate commands the static agent's tethers end a median 0.36 km apart with
s = 0.1 and 1.1 km with s = 0 (the per-tether limits split common commands).

With ``reel_frame: modes`` (a training key) the policy's N reel components are mode
amplitudes m = (c, d_1 .. d_{N-1}) in [-1, 1]:

    r = clip(c 1 + s sqrt(2) H d, -1, 1),

H the N x (N-1) Helmert basis of the zero-sum vectors (orthonormal columns; for N = 2,
H = (-1, 1)/sqrt(2), so r_1 = c - s d, r_2 = c + s d) and s = ``reel_differential_scale``
in [0, 1].  So c moves every reel alike and the differential modes reach at most s of the
full scale: exploration noise of the policy's std then splits the tethers s times less,
while a policy that needs a differential reel (a damper) still has one.  With s = 0 every
reel takes the common action c and the differential components are ignored (the policy
keeps N reel outputs, so a model's action space does not depend on s): the tethers differ
only where the env's per-tether limits (tension reach, governor, floor) act differently.
The result r is the per-tether reel action the next map takes (the env's rate command, or
with ``reel_action: delta`` the rate change of :mod:`agents.reel_delta`).  Like
:mod:`agents.line_frame` this is an action parameterisation, with no feedback law in it; a
model trained with it acts in the standard env through :class:`agents.sb3_policy.SB3Policy`
(its sidecar says ``"reel_frame": "modes"`` and the scale).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

__all__ = ["REEL_FRAMES", "ReelModeActions", "ReelModeVecEnv", "helmert_basis"]

#: ``reel_frame`` values: one action per tether; common and differential modes
REEL_FRAMES = ("tether", "modes")


def helmert_basis(n: int) -> np.ndarray:
    """The N x (N-1) Helmert basis: orthonormal columns, each summing to zero.

    Column k (k = 1 .. N-1) is (1, .., 1, -k, 0, .., 0)/sqrt(k (k+1)) with k ones, negated
    so that for N = 2 it is (-1, 1)/sqrt(2) (the second tether's reel minus the first's).
    """
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n = {n!r}: allowed an integer >= 1 (the number of tethers)")
    h = np.zeros((int(n), max(int(n) - 1, 0)))
    for k in range(1, int(n)):
        h[:k, k - 1] = -1.0
        h[k, k - 1] = float(k)
        h[:, k - 1] /= np.sqrt(k * (k + 1.0))
    return h


class ReelModeActions:
    """The map from mode amplitudes to per-tether reel actions (module docstring).

    Args:
        n_tethers: N, the number of reels (the first N action components).
        differential_scale: ``reel_differential_scale`` s in [0, 1], the reach of each
            differential mode in units of the full reel scale (0: common reels only).
    """

    def __init__(self, n_tethers: int, differential_scale: float = 1.0):
        scale = float(differential_scale)
        if not (np.isfinite(scale) and 0.0 <= scale <= 1.0):
            raise ValueError(f"reel_differential_scale = {differential_scale!r}: allowed "
                             "[0, 1]")
        self.n = int(n_tethers)
        self.scale = scale
        #: (N, N): the columns map (c, d_1 .. d_{N-1}) to per-tether reel actions
        self.matrix = np.concatenate(
            [np.ones((self.n, 1)), scale * np.sqrt(2.0) * helmert_basis(self.n)], axis=1)

    def to_env(self, actions: np.ndarray) -> np.ndarray:
        """Per-tether actions for agent actions (B, A) or (A,) whose first N components are
        mode amplitudes; the other components pass unchanged.  float32, the reels in [-1, 1]."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        if a.shape[-1] < self.n:
            raise ValueError(f"actions have {a.shape[-1]} components, fewer than the "
                             f"{self.n} reels")
        out = a.copy()
        out[..., :self.n] = np.clip(a[..., :self.n] @ self.matrix.T, -1.0, 1.0)
        return out.astype(np.float32)

    def from_env(self, reels: np.ndarray) -> np.ndarray:
        """The mode amplitudes (..., N) of per-tether reel actions (..., N) (the inverse of
        the linear part, before clipping; may fall outside [-1, 1]).  With s = 0 the least-
        squares one: c the mean reel, the differential amplitudes 0."""
        r = np.asarray(reels, dtype=np.float64)
        if self.scale == 0.0:
            return np.concatenate([r.mean(axis=-1, keepdims=True),
                                   np.zeros(r.shape[:-1] + (self.n - 1,))], axis=-1)
        return np.linalg.solve(self.matrix, r[..., None])[..., 0]


class ReelModeVecEnv(VecEnvWrapper):
    """SB3 VecEnv wrapper whose first N actions are reel modes (:class:`ReelModeActions`).

    Put it outermost among the action maps (the agent's side): on the SB3VecEnv, a
    :class:`agents.line_frame.LineFrameVecEnv` or a :class:`agents.reel_delta.ReelDeltaVecEnv`.
    """

    def __init__(self, venv: VecEnv, modes: ReelModeActions):
        super().__init__(venv)
        self.modes = modes

    def reset(self):
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.modes.to_env(actions))

    def step_wait(self):
        return self.venv.step_wait()
