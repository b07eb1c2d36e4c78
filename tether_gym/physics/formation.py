"""Formation parameters: masses in kg -> mass ratios, and initial states.

A :class:`Formation` holds the parent mass and any number N >= 1 of
subsatellite masses (kg, the SI boundary) and gives the nondimensional mass
ratios mu_i = m_i / m of Eq. (10) that every other function of the physics
core takes.  Tether lengths are not part of it: they come, with their first
two time derivatives, from a prescribed law (:mod:`.laws`) or from the caller
(the environment's reel actuator) at each instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import eom


@dataclass(frozen=True)
class Formation:
    """Hub-and-spoke formation: one parent, N subsatellites.

    Args:
        parent_mass_kg: [kg] mass of the parent satellite, > 0.
        sub_masses_kg: [kg] masses of the N >= 1 subsatellites, each > 0.
    """

    parent_mass_kg: float
    sub_masses_kg: tuple[float, ...]

    def __post_init__(self):
        masses = tuple(float(m) for m in np.atleast_1d(self.sub_masses_kg))
        object.__setattr__(self, "sub_masses_kg", masses)
        object.__setattr__(self, "parent_mass_kg", float(self.parent_mass_kg))
        eom.mass_ratios_from_masses(self.parent_mass_kg, masses)  # validates

    @property
    def n_tethers(self) -> int:
        return len(self.sub_masses_kg)

    @property
    def total_mass_kg(self) -> float:
        return self.parent_mass_kg + sum(self.sub_masses_kg)

    @property
    def mass_ratios(self) -> np.ndarray:
        """mu_i = m_i / m (Eq. 10), length N."""
        return eom.mass_ratios_from_masses(self.parent_mass_kg, self.sub_masses_kg)

    @property
    def parent_ratio(self) -> float:
        """mu_P = m_P / m = 1 - sum(mu_i)."""
        return self.parent_mass_kg / self.total_mass_kg

    def initial_state(self, parent_state, theta, phi, theta_dot, phi_dot) -> np.ndarray:
        """Internal state (eom's layout) from the parent state and tether angles.

        Args:
            parent_state: [x, y, z, x', y', z'] in S_L units (eps*ell, eps*ell*n).
            theta, phi: tether angles [rad] (Eq. 1), length N each.
            theta_dot, phi_dot: their rates (units of n), length N each.
        """
        n = self.n_tethers
        parent = np.asarray(parent_state, dtype=np.float64)
        if parent.shape != (6,) or not np.all(np.isfinite(parent)):
            raise ValueError(f"parent_state must be 6 finite numbers, got {parent_state!r}")
        arrays = []
        for name, value in (("theta", theta), ("phi", phi), ("theta_dot", theta_dot),
                            ("phi_dot", phi_dot)):
            a = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,))
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite, got {value!r}")
            arrays.append(a)
        th, ph, thd, phd = arrays
        q = np.concatenate([parent[:3], th, ph])
        qd = np.concatenate([parent[3:], thd, phd])
        return eom.pack_state(q, qd)
