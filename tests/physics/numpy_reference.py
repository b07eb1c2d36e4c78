"""The corrected equations of motion in plain numpy: the reference the compiled kernel is
checked against (``test_numpy_reference.py``), and the numpy side of the benchmark's speed
ratio (``benchmarks/bench_physics.py`` imports it from here).

:func:`rhs_numpy` is a transcription of ``eom._rhs_corrected`` written independently of the
numba kernel (vectorised over a batch, another summation order); agreement to ~1e-15 on random
states is a check of both.  :func:`random_formations` draws valid inputs.
"""

from __future__ import annotations

import numpy as np

from tether_gym.physics import eom, units

#: Southern Genesis halo as printed in the paper (Sec. IV.A): x0, z0, y0'.
GENESIS_SOUTH = (-0.198127, -0.179589, 1.088221)


def rhs_numpy(ys, ls, lds, ldds, mus, fps, fsubs):
    """The corrected equations in plain numpy, vectorised over a batch.

    A line-by-line transcription of ``eom._rhs_corrected`` (same state layout,
    same units): ys (B, 6+6N), ls/lds/ldds/mus (B, N), fps (B, 3),
    fsubs (B, N, 3).  Returns (dy (B, 6+6N), tension (B, N)).
    """
    ys = np.asarray(ys, dtype=np.float64)
    nb = ys.shape[0]
    n_sub = mus.shape[1]
    K = eom.K_GRAV
    X = 1.0 + ys[:, 0]
    Y = ys[:, 1]
    Z = ys[:, 2]
    invR = 1.0 / np.sqrt(X * X + Y * Y + Z * Z)
    iR3 = invR * invR * invR
    iR5 = iR3 * invR * invR
    iR7 = iR5 * invR * invR
    muP = 1.0 - mus.sum(axis=1)

    tet = ys[:, 6:].reshape(nb, n_sub, 6)
    u0, u1, u2 = tet[..., 0], tet[..., 1], tet[..., 2]
    w0, w1, w2 = tet[..., 3], tet[..., 4], tet[..., 5]
    Xc, Yc, Zc = X[:, None], Y[:, None], Z[:, None]
    iR3c, iR5c, iR7c = iR3[:, None], iR5[:, None], iR7[:, None]
    r0, r1, r2 = ls * u0, ls * u1, ls * u2
    rp0 = lds * u0 + ls * w0
    rp1 = lds * u1 + ls * w1
    Rr = Xc * r0 + Yc * r1 + Zc * r2
    # dipole + quadrupole force on the subsatellite (gradient in r) ...
    a3 = 3.0 * Rr * iR5c
    dr0 = K * (a3 * Xc - iR3c * r0)
    dr1 = K * (a3 * Yc - iR3c * r1)
    dr2 = K * (a3 * Zc - iR3c * r2)
    # ... and its pull on the parent (gradient in R)
    qR = -7.5 * Rr * Rr * iR7c + 1.5 * ls * ls * iR5c
    dR0 = dr0 + K * (a3 * r0 + qR * Xc)
    dR1 = dr1 + K * (a3 * r1 + qR * Yc)
    dR2 = dr2 + K * (a3 * r2 + qR * Zc)
    # Coriolis and tidal terms of r_i
    C0 = -2.0 * rp1 - 3.0 * r0
    C1 = 2.0 * rp0
    C2 = r2
    # known part of r_i''
    ww = w0 * w0 + w1 * w1 + w2 * w2
    kr = ldds - ls * ww
    k0 = kr * u0 + 2.0 * lds * w0
    k1 = kr * u1 + 2.0 * lds * w1
    k2 = kr * u2 + 2.0 * lds * w2
    e0 = dr0 - C0 + fsubs[..., 0] - k0
    e1 = dr1 - C1 + fsubs[..., 1] - k1
    e2 = dr2 - C2 + fsubs[..., 2] - k2
    sdR0, sdR1, sdR2 = (mus * dR0).sum(1), (mus * dR1).sum(1), (mus * dR2).sum(1)
    sC0, sC1, sC2 = (mus * C0).sum(1), (mus * C1).sum(1), (mus * C2).sum(1)
    sk0, sk1, sk2 = (mus * k0).sum(1), (mus * k1).sum(1), (mus * k2).sum(1)

    com0 = -sdR0 - fps[:, 0] + sC0 + sk0
    com1 = -sdR1 - fps[:, 1] + sC1 + sk1
    com2 = -sdR2 - fps[:, 2] + sC2 + sk2
    c0 = e0 + com0[:, None]
    c1 = e1 + com1[:, None]
    c2 = e2 + com2[:, None]
    # M s = sum mu_j P_j c_j, M = mu_P I + sum mu_j u_j u_j^T
    m00 = muP + (mus * u0 * u0).sum(1)
    m11 = muP + (mus * u1 * u1).sum(1)
    m22 = muP + (mus * u2 * u2).sum(1)
    m01 = (mus * u0 * u1).sum(1)
    m02 = (mus * u0 * u2).sum(1)
    m12 = (mus * u1 * u2).sum(1)
    uc = u0 * c0 + u1 * c1 + u2 * c2
    b0 = (mus * (c0 - uc * u0)).sum(1)
    b1 = (mus * (c1 - uc * u1)).sum(1)
    b2 = (mus * (c2 - uc * u2)).sum(1)
    # Cramer's rule, as eom._solve3_spd
    q00 = m11 * m22 - m12 * m12
    q01 = m02 * m12 - m01 * m22
    q02 = m01 * m12 - m02 * m11
    q11 = m00 * m22 - m02 * m02
    q12 = m01 * m02 - m00 * m12
    q22 = m00 * m11 - m01 * m01
    inv = 1.0 / (m00 * q00 + m01 * q01 + m02 * q02)
    s0 = (q00 * b0 + q01 * b1 + q02 * b2) * inv
    s1 = (q01 * b0 + q11 * b1 + q12 * b2) * inv
    s2 = (q02 * b0 + q12 * b1 + q22 * b2) * inv

    g0 = c0 + s0[:, None]
    g1 = c1 + s1[:, None]
    g2 = c2 + s2[:, None]
    tens = u0 * g0 + u1 * g1 + u2 * g2
    il = 1.0 / ls
    dy = np.empty_like(ys)
    dt = dy[:, 6:].reshape(nb, n_sub, 6)
    dt[..., 0] = w0
    dt[..., 1] = w1
    dt[..., 2] = w2
    dt[..., 3] = (g0 - tens * u0) * il - ww * u0
    dt[..., 4] = (g1 - tens * u1) * il - ww * u1
    dt[..., 5] = (g2 - tens * u2) * il - ww * u2
    rest0 = sdR0 + fps[:, 0] - sk0 - s0 - sC0
    rest1 = sdR1 + fps[:, 1] - sk1 - s1 - sC1
    rest2 = sdR2 + fps[:, 2] - sk2 - s2 - sC2
    dy[:, 0:3] = ys[:, 3:6]
    # 3 X - K X / R^3 (K = 3) without its O(1) cancellation, as eom._hill_x
    d = ys[:, 0] * (2.0 + ys[:, 0]) + Y * Y + Z * Z
    big_r = np.sqrt(1.0 + d)
    hill_x = 3.0 * X * (d / (big_r + 1.0)) * (big_r * big_r + big_r + 1.0) / big_r**3
    dy[:, 3] = 2.0 * ys[:, 4] + hill_x + rest0
    dy[:, 4] = -2.0 * ys[:, 3] - K * Y * iR3 + rest1
    dy[:, 5] = -Z - K * Z * iR3 + rest2
    return dy, tens


def random_formations(rng, n_batch, n_sub, spin_range=(5.0, 3000.0)):
    """Random valid inputs of the right-hand side: (ys, ls, lds, ldds, mus, fps, fsubs).

    Parents within 0.3 of the halo's start point with O(1) velocities, tether
    directions uniform on the sphere, spins log-uniform in ``spin_range``
    (units of n) about random axes, lengths log-uniform in 10 m .. 10 km,
    l'/l and l''/l uniform in (-1, 1), mass ratios with a parent share >= 5 %,
    forces on the subsatellites ~l and on the parent ~0.1 min(l spin^2).
    """
    x0, z0, vy0 = GENESIS_SOUTH
    pos = np.array([x0, 0.0, z0]) + rng.uniform(-0.3, 0.3, (n_batch, 3))
    vel = np.array([0.0, vy0, 0.0]) + rng.normal(0.0, 0.5, (n_batch, 3))
    u = rng.normal(size=(n_batch, n_sub, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = rng.normal(size=(n_batch, n_sub, 3))
    w -= np.sum(w * u, axis=-1, keepdims=True) * u
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    spin = np.exp(rng.uniform(*np.log(spin_range), (n_batch, n_sub)))
    w *= spin[..., None]
    ys = np.concatenate([pos, vel, np.concatenate([u, w], -1).reshape(n_batch, 6 * n_sub)], 1)
    ls = np.exp(rng.uniform(np.log(units.m_to_nd(10.0)), np.log(units.km_to_nd(10.0)),
                            (n_batch, n_sub)))
    lds = ls * rng.uniform(-1.0, 1.0, (n_batch, n_sub))
    ldds = ls * rng.uniform(-1.0, 1.0, (n_batch, n_sub))
    mus = 0.95 * rng.dirichlet(np.ones(n_sub + 1), n_batch)[:, :n_sub]
    # parent force at 10 % of the smallest centripetal term, so that tensions stay positive
    fps = 0.1 * (ls * spin**2).min(1)[:, None] * rng.normal(0.0, 1.0, (n_batch, 3))
    fsubs = ls[..., None] * rng.normal(0.0, 1.0, (n_batch, n_sub, 3))
    return ys, ls, lds, ldds, mus, fps, fsubs


def match_errors(dy, tens, dy_ref, tens_ref) -> dict:
    """The error measures of :func:`compare_numpy_to_kernel` for (B, 6+6N) / (B, N) arrays."""
    nb = dy.shape[0]
    diff = np.abs(dy - dy_ref).reshape(nb, -1, 3).max(-1)
    scale = np.abs(dy_ref).reshape(nb, -1, 3).max(-1)
    dt = np.abs(tens - tens_ref)
    return {
        "abs_dy": float(np.max(np.abs(dy - dy_ref))),
        "rel_dy": float(np.max(diff / np.maximum(scale, 1e-300))),
        "rel_tension": float(np.max(dt.max(1) / np.abs(tens_ref).max(1))),
        "rel_tension_elementwise": float(np.max(dt / np.abs(tens_ref))),
    }


def kernel_batch(ys, ls, lds, ldds, mus, fps, fsubs):
    """(dy, tension, status) of the compiled kernel for a batch (corrected equations)."""
    dys = np.empty_like(ys)
    tens = np.empty_like(ls)
    status = eom.formation_rhs_batch(ys, ls, lds, ldds, mus, fps, fsubs, eom.MODEL_CORRECTED,
                                     dys, tens)
    return dys, tens, status
