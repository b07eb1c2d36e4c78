"""Equations of motion of the hub-and-spoke tethered formation in Hill's problem.

Model (seed paper, Sec. II): a parent satellite and N subsatellites joined to it
by massless, inextensible, taut tethers of prescribed length l_i(tau), in the
Sun–Earth Hill problem about L2.  The Lagrangian is that of Eqs. (4)–(8): the
tidal term of every body is kept exactly (it is quadratic), Earth's monopole on
each subsatellite is expanded through l^2/R^3 as in Eq. (8).  Everything is
nondimensional (see :mod:`tether_gym.physics.units`): positions in S_L units of
eps*ell, time tau = n t, forces per unit mass in eps*ell*n^2.

Formulation
-----------
The paper writes the equations in the spherical angles theta_i, phi_i of each
tether, which are singular at phi = 0, pi, and in a form whose tether equations
(13a, 13b) carry O(l) terms that cancel to leave O(l^2): evaluated in floating
point they lose ~1e-16/l of relative accuracy.  Internally we use instead, for
each tether, its unit vector u_i (S_P axes) and u_i' (the derivative in the
rotating frame), and we eliminate the parent's acceleration analytically:

* the subsatellite's equation minus the parent's equation contains only the
  relative acceleration r_i'' - sum_j mu_j r_j'' and O(l) forces
  (dipole and quadrupole gravity, Coriolis and tidal terms of r_i), so
  u_i'' = O(1) is computed from O(l) quantities divided once by l;
* the N tension multipliers and the parent's recoil are found from one 3x3
  symmetric positive-definite system M s = sum mu_j P_j c_j,
  M = mu_P I + sum mu_j u_j u_j^T, P_j = I - u_j u_j^T.

This is the same Lagrangian as the paper's; it is verified in the tests
against Euler–Lagrange residuals computed by automatic differentiation of the
Lagrangian, and against the printed Eqs. (12)–(13) after the errata.

Internal state layout (one place; :func:`pack_state`, :func:`unpack_state`)
--------------------------------------------------------------------------

=================  =====================================================
index              content
=================  =====================================================
0:3                parent position x, y, z (S_L, units eps*ell, origin L2)
3:6                parent velocity x', y', z' (rotating frame, eps*ell*n)
6+6i : 9+6i        u_i, unit vector parent -> subsatellite i (S_P axes)
9+6i : 12+6i       u_i' (rotating frame, 1/tau), with u_i . u_i' = 0
=================  =====================================================

so ``len(y) == 6 + 6 N``.  Tether i's position relative to the parent is
r_i = l_i u_i (Eq. 1 with u_i = (cos th sin ph, sin th sin ph, cos ph)).

Equation sets (``equations=``)
-----------------------------
``"corrected"`` (default)
    the Lagrangian's equations, in the singularity-free form above.
``"paper"``
    Eq. (12) with Appendix A exactly as printed, and Eqs. (13a–c) with
    Appendix B, solved for the accelerations in the spherical angles.  The
    three misprints in Appendix A (see ``docs/physics.md``) are kept.
``"paper-errata"``
    the same printed angle form with the three Appendix A corrections
    applied; equal to ``"corrected"`` up to round-off (the cross-check).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .units import EPS, force_nd_to_newton

#: 1/eps^3 = 3 (Hill's problem in S_L units) exactly, since eps = 3^(-1/3).  Computed as
#: 1/EPS**3 it is 3 + 8.9e-16, which moves L2 off x = 0 and biased the static x_e by 4e-6
#: relative (8e-4 at mu = 1/1000); see :func:`_hill_x`.
K_GRAV: float = 3.0


@njit(cache=True)
def _hill_x(x, y, z):
    """3 X - 3 X / R^3, X = 1 + x, R^2 = X^2 + y^2 + z^2: the Sun's tidal and the Earth's
    monopole acceleration along x in S_L units (K = 1/eps^3 = 3), without the cancellation of
    its two O(1) terms near L2.  Written as 3 X (R - 1)(R^2 + R + 1)/R^3 with
    R - 1 = (2x + x^2 + y^2 + z^2)/(R + 1), it keeps full relative precision as x -> 0, where
    the direct form loses ~1e-16 absolute (the static formation's x_e is only ~3e-11)."""
    d = x * (2.0 + x) + y * y + z * z
    big_r = math.sqrt(1.0 + d)
    return 3.0 * (1.0 + x) * (d / (big_r + 1.0)) * (big_r * big_r + big_r + 1.0) / (
        big_r * big_r * big_r)

MODEL_CORRECTED = 0
MODEL_PAPER = 1
MODEL_PAPER_ERRATA = 2
EQUATION_SETS = {
    "corrected": MODEL_CORRECTED,
    "paper": MODEL_PAPER,
    "paper-errata": MODEL_PAPER_ERRATA,
}

#: Kernel status codes.
STATUS_OK = 0
STATUS_SINGULAR_ANGLES = 1  # printed equations at sin(phi) ~ 0
STATUS_NONFINITE = 2

_SIN_PHI_MIN = 1e-9


# ----------------------------------------------------------------------------
# Compiled kernels
# ----------------------------------------------------------------------------


@njit(cache=True)
def _solve3_spd(m00, m01, m02, m11, m12, m22, b0, b1, b2):
    """Solve a symmetric 3x3 system by Cramer's rule (M is well conditioned here)."""
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    det = m00 * c00 + m01 * c01 + m02 * c02
    inv = 1.0 / det
    return (
        (c00 * b0 + c01 * b1 + c02 * b2) * inv,
        (c01 * b0 + c11 * b1 + c12 * b2) * inv,
        (c02 * b0 + c12 * b1 + c22 * b2) * inv,
    )


@njit(cache=True)
def _rhs_corrected(y, l, ld, ldd, mu, fp, fsub, dy, tens):
    """Right-hand side of the corrected equations in the internal state layout.

    y: internal state (6+6N); l, ld, ldd: tether length and its first two tau
    derivatives (N,); mu: mass ratios m_i/m (N,); fp: force on the parent per
    unit total mass (3,); fsub: external force on each subsatellite per unit
    subsatellite mass, acting as a generalized force on r_i only (N, 3).
    Writes dy (6+6N) and tens (N): T_i / (m_i n^2 eps ell).  Returns a status.
    """
    n_sub = mu.shape[0]
    X = 1.0 + y[0]
    Y = y[1]
    Z = y[2]
    R2 = X * X + Y * Y + Z * Z
    invR = 1.0 / math.sqrt(R2)
    iR3 = invR * invR * invR
    iR5 = iR3 * invR * invR
    iR7 = iR5 * invR * invR
    muP = 1.0
    for i in range(n_sub):
        muP -= mu[i]

    e = np.empty((n_sub, 3))
    sdR0 = 0.0
    sdR1 = 0.0
    sdR2 = 0.0
    sC0 = 0.0
    sC1 = 0.0
    sC2 = 0.0
    sk0 = 0.0
    sk1 = 0.0
    sk2 = 0.0
    for i in range(n_sub):
        b = 6 + 6 * i
        u0 = y[b]
        u1 = y[b + 1]
        u2 = y[b + 2]
        w0 = y[b + 3]
        w1 = y[b + 4]
        w2 = y[b + 5]
        li = l[i]
        ldi = ld[i]
        r0 = li * u0
        r1 = li * u1
        r2 = li * u2
        rp0 = ldi * u0 + li * w0
        rp1 = ldi * u1 + li * w1
        Rr = X * r0 + Y * r1 + Z * r2
        # gradient of the expanded potential U(R, r) (Eq. 8) minus the monopole:
        # with respect to r (dipole + quadrupole force on the subsatellite) ...
        a3 = 3.0 * Rr * iR5
        dr0 = K_GRAV * (a3 * X - iR3 * r0)
        dr1 = K_GRAV * (a3 * Y - iR3 * r1)
        dr2 = K_GRAV * (a3 * Z - iR3 * r2)
        # ... and with respect to R (the subsatellite's pull on the parent's
        # coordinates): the same dipole part plus the quadrupole's R-gradient.
        qR = -7.5 * Rr * Rr * iR7 + 1.5 * li * li * iR5
        dR0 = dr0 + K_GRAV * (a3 * r0 + qR * X)
        dR1 = dr1 + K_GRAV * (a3 * r1 + qR * Y)
        dR2 = dr2 + K_GRAV * (a3 * r2 + qR * Z)
        # Coriolis and tidal terms of r_i: D(r) = r'' + C(r', r)
        C0 = -2.0 * rp1 - 3.0 * r0
        C1 = 2.0 * rp0
        C2 = r2
        # known part of r_i'' = k_i + l_i * (tangential part of u_i'')
        ww = w0 * w0 + w1 * w1 + w2 * w2
        kr = ldd[i] - li * ww
        k0 = kr * u0 + 2.0 * ldi * w0
        k1 = kr * u1 + 2.0 * ldi * w1
        k2 = kr * u2 + 2.0 * ldi * w2
        e[i, 0] = dr0 - C0 + fsub[i, 0] - k0
        e[i, 1] = dr1 - C1 + fsub[i, 1] - k1
        e[i, 2] = dr2 - C2 + fsub[i, 2] - k2
        m = mu[i]
        sdR0 += m * dR0
        sdR1 += m * dR1
        sdR2 += m * dR2
        sC0 += m * C0
        sC1 += m * C1
        sC2 += m * C2
        sk0 += m * k0
        sk1 += m * k1
        sk2 += m * k2

    com0 = -sdR0 - fp[0] + sC0 + sk0
    com1 = -sdR1 - fp[1] + sC1 + sk1
    com2 = -sdR2 - fp[2] + sC2 + sk2
    m00 = muP
    m11 = muP
    m22 = muP
    m01 = 0.0
    m02 = 0.0
    m12 = 0.0
    b0 = 0.0
    b1 = 0.0
    b2 = 0.0
    for i in range(n_sub):
        b = 6 + 6 * i
        u0 = y[b]
        u1 = y[b + 1]
        u2 = y[b + 2]
        c0 = e[i, 0] + com0
        c1 = e[i, 1] + com1
        c2 = e[i, 2] + com2
        e[i, 0] = c0
        e[i, 1] = c1
        e[i, 2] = c2
        m = mu[i]
        m00 += m * u0 * u0
        m11 += m * u1 * u1
        m22 += m * u2 * u2
        m01 += m * u0 * u1
        m02 += m * u0 * u2
        m12 += m * u1 * u2
        uc = u0 * c0 + u1 * c1 + u2 * c2
        b0 += m * (c0 - uc * u0)
        b1 += m * (c1 - uc * u1)
        b2 += m * (c2 - uc * u2)
    s0, s1, s2 = _solve3_spd(m00, m01, m02, m11, m12, m22, b0, b1, b2)

    for i in range(n_sub):
        b = 6 + 6 * i
        u0 = y[b]
        u1 = y[b + 1]
        u2 = y[b + 2]
        w0 = y[b + 3]
        w1 = y[b + 4]
        w2 = y[b + 5]
        g0 = e[i, 0] + s0
        g1 = e[i, 1] + s1
        g2 = e[i, 2] + s2
        tau_i = u0 * g0 + u1 * g1 + u2 * g2
        tens[i] = tau_i
        ww = w0 * w0 + w1 * w1 + w2 * w2
        il = 1.0 / l[i]
        dy[b] = w0
        dy[b + 1] = w1
        dy[b + 2] = w2
        dy[b + 3] = (g0 - tau_i * u0) * il - ww * u0
        dy[b + 4] = (g1 - tau_i * u1) * il - ww * u1
        dy[b + 5] = (g2 - tau_i * u2) * il - ww * u2

    # parent: D(R) = G0 + sum mu dR + fp - sum mu (r_j'' + C_j),
    # sum mu r_j'' = sum mu k_j + s
    rest0 = sdR0 + fp[0] - sk0 - s0 - sC0
    rest1 = sdR1 + fp[1] - sk1 - s1 - sC1
    rest2 = sdR2 + fp[2] - sk2 - s2 - sC2
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = 2.0 * y[4] + _hill_x(y[0], Y, Z) + rest0  # 3 X - K X / R^3
    dy[4] = -2.0 * y[3] - K_GRAV * Y * iR3 + rest1
    dy[5] = -Z - K_GRAV * Z * iR3 + rest2
    return STATUS_OK


@njit(cache=True)
def _paper_system(q, qd, l, ld, ldd, mu, fp, qth, qph, ql, printed, acc, tens):
    """The paper's Eqs. (12), (13a–c) in spherical angles, solved for q''.

    q = [x, y, z, th_1..th_N, ph_1..ph_N], qd its tau derivative.  ``printed``
    True keeps Appendix A as published; False applies the three errata.  qth,
    qph: generalized forces Q_theta, Q_phi / (m_i n^2 ell^2 eps^2); ql: Q_L /
    (m_i n^2 ell eps) (extra generalized force along the tether).  Writes acc
    (3+2N) and tens (N) = -Q_L (Eq. 13c).  Returns a status.
    """
    n_sub = mu.shape[0]
    nq = 3 + 2 * n_sub
    x = q[0]
    yy = q[1]
    z = q[2]
    xd = qd[0]
    yd = qd[1]
    X = 1.0 + x
    Rn = math.sqrt(X * X + yy * yy + z * z)
    rp = EPS * Rn
    ir3 = 1.0 / rp**3
    ir4 = 1.0 / rp**4
    rho0 = X / Rn
    rho1 = yy / Rn
    rho2 = z / Rn
    sig_f = -1.0 if printed else 1.0
    sig_z = 1.0 if printed else -1.0

    A = np.zeros((nq, nq))
    rhs = np.zeros(nq)
    A[0, 0] = 1.0
    A[1, 1] = 1.0
    A[2, 2] = 1.0
    rhs[0] = 2.0 * yd + _hill_x(x, yy, z) + fp[0]  # (3 - 1/r^3) X, r = eps R
    rhs[1] = -2.0 * xd - yy * ir3 + fp[1]
    rhs[2] = -(1.0 + ir3) * z + fp[2]
    for i in range(n_sub):
        th = q[3 + i]
        ph = q[3 + n_sub + i]
        thd = qd[3 + i]
        phd = qd[3 + n_sub + i]
        st = math.sin(th)
        ct = math.cos(th)
        sp = math.sin(ph)
        cp = math.cos(ph)
        if abs(sp) < _SIN_PHI_MIN:
            return STATUS_SINGULAR_ANGLES
        li = l[i]
        ldi = ld[i]
        lddi = ldd[i]
        m = mu[i]
        u0 = ct * sp
        u1 = st * sp
        u2 = cp
        pu = rho0 * u0 + rho1 * u1 + rho2 * u2
        f0 = (u0 - 3.0 * pu * rho0) * ir3
        f1 = (u1 - 3.0 * pu * rho1) * ir3
        f2 = (u2 - 3.0 * pu * rho2) * ir3
        gfac = 3.0 * EPS * li * li * ir4 / 2.0
        g0 = gfac * (5.0 * pu * pu * rho0 - 2.0 * pu * u0 - rho0)
        g1 = gfac * (5.0 * pu * pu * rho1 - 2.0 * pu * u1 - rho1)
        g2 = gfac * (5.0 * pu * pu * rho2 - 2.0 * pu * u2 - rho2)
        w1 = thd + 1.0
        L1 = ldi if printed else lddi
        # Eq. (12a) with (A1)
        j_th = 3 + i
        j_ph = 3 + n_sub + i
        A[0, j_th] += m * li * (-st * sp)
        A[0, j_ph] += m * li * (ct * cp)
        rhs[0] -= m * (
            li * (-2.0 * phd * w1 * st * cp - (phd * phd + w1 * w1 + 2.0) * ct * sp + sig_f * f0)
            + g0
            + 2.0 * ldi * (-w1 * st * sp + phd * ct * cp)
            + L1 * ct * sp
        )
        # Eq. (12b) with (A2)
        A[1, j_th] += m * li * (ct * sp)
        A[1, j_ph] += m * li * (st * cp)
        rhs[1] -= m * (
            li * (2.0 * phd * w1 * ct * cp - (phd * phd + w1 * w1 - 1.0) * st * sp + sig_f * f1)
            + g1
            + 2.0 * ldi * (w1 * ct * sp + phd * st * cp)
            + lddi * st * sp
        )
        # Eq. (12c) with (A3)
        A[2, j_ph] += m * li * (-sp)
        rhs[2] -= m * (
            li * (-(phd * phd - 1.0) * cp + sig_f * f2)
            + g2
            + sig_z * 2.0 * ldi * phd * sp
            + lddi * cp
        )
        # Appendix B
        lam = li / (EPS * rp * rp) - 3.0 * li * li * pu * ir3
        dpu_th = -rho0 * st * sp + rho1 * ct * sp
        dpu_ph = rho0 * ct * cp + rho1 * st * cp - rho2 * sp
        # Eq. (13a)
        A[j_th, j_th] = li * li * sp * sp
        A[j_th, 0] = -st * li * sp
        A[j_th, 1] = ct * li * sp
        rhs[j_th] = qth[i] - (
            phd * w1 * li * li * math.sin(2.0 * ph)
            + (2.0 * (xd * ct + yd * st) + 3.0 * X * st) * li * sp
            + 1.5 * li * li * sp * sp * math.sin(2.0 * th)
            + lam * dpu_th
            + 2.0 * li * w1 * ldi * sp * sp
        )
        # Eq. (13b)
        A[j_ph, j_ph] = li * li
        A[j_ph, 0] = ct * li * cp
        A[j_ph, 1] = st * li * cp
        A[j_ph, 2] = -li * sp
        rhs[j_ph] = qph[i] - (
            -z * li * sp
            + (2.0 * (xd * st - yd * ct) - 3.0 * X * ct) * li * cp
            - 0.5 * (w1 * w1 + 3.0 * ct * ct) * li * li * math.sin(2.0 * ph)
            + lam * dpu_ph
            + 2.0 * li * phd * ldi
        )
    sol = np.linalg.solve(A, rhs)
    for k in range(nq):
        acc[k] = sol[k]
    for i in range(n_sub):
        th = q[3 + i]
        ph = q[3 + n_sub + i]
        thd = qd[3 + i]
        phd = qd[3 + n_sub + i]
        st = math.sin(th)
        ct = math.cos(th)
        sp = math.sin(ph)
        cp = math.cos(ph)
        li = l[i]
        u0 = ct * sp
        u1 = st * sp
        u2 = cp
        pu = rho0 * u0 + rho1 * u1 + rho2 * u2
        lam = li / (EPS * rp * rp) - 3.0 * li * li * pu * ir3
        lam_l = lam * pu / li + li * ir3
        w1 = thd + 1.0
        # Eq. (13c): left side = Q_L; tension T = -Q_L (positive when taut)
        lhs = (
            ldd[i]
            + (sol[0] * ct + sol[1] * st) * sp
            + (sol[2] + z) * cp
            + (2.0 * (xd * st - yd * ct) - 3.0 * X * ct) * sp
            - (3.0 * ct * ct * sp * sp - 1.0) * li
            - (w1 * w1 * sp * sp + phd * phd) * li
            + lam_l
        )
        tens[i] = -(lhs - ql[i])
    return STATUS_OK


@njit(cache=True)
def _rhs_paper_internal(y, l, ld, ldd, mu, fp, fsub, printed, dy, tens):
    """Printed (or errata) angle equations mapped to the internal state layout."""
    n_sub = mu.shape[0]
    q = np.empty(3 + 2 * n_sub)
    qd = np.empty(3 + 2 * n_sub)
    qth = np.empty(n_sub)
    qph = np.empty(n_sub)
    ql = np.empty(n_sub)
    for k in range(3):
        q[k] = y[k]
        qd[k] = y[3 + k]
    for i in range(n_sub):
        b = 6 + 6 * i
        u0 = y[b]
        u1 = y[b + 1]
        u2 = y[b + 2]
        w0 = y[b + 3]
        w1 = y[b + 4]
        w2 = y[b + 5]
        sp = math.sqrt(u0 * u0 + u1 * u1)
        if sp < _SIN_PHI_MIN:
            return STATUS_SINGULAR_ANGLES
        th = math.atan2(u1, u0)
        ph = math.atan2(sp, u2)
        q[3 + i] = th
        q[3 + n_sub + i] = ph
        qd[3 + i] = (u0 * w1 - u1 * w0) / (sp * sp)
        qd[3 + n_sub + i] = -w2 / sp
        ct = u0 / sp
        st = u1 / sp
        cp = u2
        # generalized forces of fsub: Q_th = f . dr/dth, Q_ph = f . dr/dph, Q_L = f . u
        qth[i] = l[i] * sp * (-st * fsub[i, 0] + ct * fsub[i, 1])
        qph[i] = l[i] * (ct * cp * fsub[i, 0] + st * cp * fsub[i, 1] - sp * fsub[i, 2])
        ql[i] = u0 * fsub[i, 0] + u1 * fsub[i, 1] + u2 * fsub[i, 2]
    acc = np.empty(3 + 2 * n_sub)
    status = _paper_system(q, qd, l, ld, ldd, mu, fp, qth, qph, ql, printed, acc, tens)
    if status != STATUS_OK:
        return status
    for k in range(3):
        dy[k] = y[3 + k]
        dy[3 + k] = acc[k]
    for i in range(n_sub):
        b = 6 + 6 * i
        th = q[3 + i]
        ph = q[3 + n_sub + i]
        thd = qd[3 + i]
        phd = qd[3 + n_sub + i]
        thdd = acc[3 + i]
        phdd = acc[3 + n_sub + i]
        st = math.sin(th)
        ct = math.cos(th)
        sp = math.sin(ph)
        cp = math.cos(ph)
        # spherical components of u'': radial, theta, phi
        a_r = -(phd * phd + sp * sp * thd * thd)
        a_t = sp * thdd + 2.0 * cp * thd * phd
        a_p = phdd - sp * cp * thd * thd
        dy[b] = y[b + 3]
        dy[b + 1] = y[b + 4]
        dy[b + 2] = y[b + 5]
        dy[b + 3] = a_r * ct * sp - a_t * st + a_p * ct * cp
        dy[b + 4] = a_r * st * sp + a_t * ct + a_p * st * cp
        dy[b + 5] = a_r * cp - a_p * sp
    return STATUS_OK


@njit(cache=True)
def formation_rhs(y, l, ld, ldd, mu, fp, fsub, model, dy, tens):
    """Compiled right-hand side shared by every propagator (internal state layout).

    Dispatches on ``model`` (MODEL_CORRECTED, MODEL_PAPER, MODEL_PAPER_ERRATA);
    see :func:`_rhs_corrected` for the arguments.  Returns a status code; on a
    non-OK status dy is unspecified.
    """
    if model == MODEL_CORRECTED:
        status = _rhs_corrected(y, l, ld, ldd, mu, fp, fsub, dy, tens)
    else:
        status = _rhs_paper_internal(y, l, ld, ldd, mu, fp, fsub, model == MODEL_PAPER, dy, tens)
    if status == STATUS_OK:
        for k in range(dy.shape[0]):
            if not math.isfinite(dy[k]):
                return STATUS_NONFINITE
    return status


@njit(cache=True)
def formation_rhs_batch(ys, ls, lds, ldds, mu, fps, fsubs, model, dys, tens):
    """Batched :func:`formation_rhs`: ys (B, 6+6N), ls/lds/ldds (B, N), mu (B, N),
    fps (B, 3), fsubs (B, N, 3); writes dys (B, 6+6N), tens (B, N); returns
    the statuses (B,)."""
    nb = ys.shape[0]
    status = np.zeros(nb, dtype=np.int64)
    for b in range(nb):
        status[b] = formation_rhs(
            ys[b], ls[b], lds[b], ldds[b], mu[b], fps[b], fsubs[b], model, dys[b], tens[b]
        )
    return status


# ----------------------------------------------------------------------------
# Validation and conversions (public, Python level)
# ----------------------------------------------------------------------------


def _as_float_array(value, name: str, ndim: int = 1) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from exc
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-dimensional, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def validate_mass_ratios(mass_ratios) -> np.ndarray:
    """Check mu_i = m_i/m: N >= 1, each mu_i > 0, parent share 1 - sum(mu) > 0."""
    mu = _as_float_array(mass_ratios, "mass_ratios")
    if mu.size == 0:
        raise ValueError("mass_ratios: need at least one subsatellite (N >= 1), got N = 0")
    if np.any(mu <= 0.0):
        raise ValueError(f"mass_ratios must be > 0 (mu_i = m_i/m), got {mu}")
    if mu.sum() >= 1.0:
        raise ValueError(
            f"mass_ratios must sum to < 1 (the parent's share 1 - sum(mu) must be > 0), "
            f"got sum {mu.sum()}"
        )
    return mu


def validate_lengths(l, ld, ldd, n_sub: int):
    """Check tether length arrays: length N, l > 0, all finite."""
    out = []
    for name, arr in (("l", l), ("ld", ld), ("ldd", ldd)):
        a = _as_float_array(arr, name)
        if a.shape != (n_sub,):
            raise ValueError(f"{name} must have length N = {n_sub}, got shape {a.shape}")
        out.append(a)
    if np.any(out[0] <= 0.0):
        raise ValueError(f"l (tether lengths) must be > 0, got {out[0]}")
    return out


def mass_ratios_from_masses(parent_mass_kg, sub_masses_kg) -> np.ndarray:
    """mu_i = m_i / (m_P + sum m_j) from masses in kg (Eq. 10); validates them."""
    mp = float(parent_mass_kg)
    ms = np.atleast_1d(np.asarray(sub_masses_kg, dtype=np.float64))
    if not math.isfinite(mp) or mp <= 0.0:
        raise ValueError(f"parent_mass_kg must be > 0, got {parent_mass_kg}")
    if ms.size == 0:
        raise ValueError("sub_masses_kg: need at least one subsatellite (N >= 1), got N = 0")
    if not np.all(np.isfinite(ms)) or np.any(ms <= 0.0):
        raise ValueError(f"sub_masses_kg must be finite and > 0, got {ms}")
    return ms / (mp + ms.sum())


def unit_vectors(theta, phi, theta_dot, phi_dot):
    """u_i and u_i' from the paper's angles (Eq. 1) and their tau rates."""
    st, ct = np.sin(theta), np.cos(theta)
    sp, cp = np.sin(phi), np.cos(phi)
    u = np.stack([ct * sp, st * sp, cp], axis=-1)
    e_th = np.stack([-st, ct, np.zeros_like(st)], axis=-1)
    e_ph = np.stack([ct * cp, st * cp, -sp], axis=-1)
    ud = (sp * theta_dot)[..., None] * e_th + np.asarray(phi_dot)[..., None] * e_ph
    return u, ud


def angles_from_unit_vectors(u, ud):
    """theta, phi, theta', phi' from u_i, u_i' (singular only where sin(phi) = 0)."""
    u = np.asarray(u)
    ud = np.asarray(ud)
    sp = np.hypot(u[..., 0], u[..., 1])
    theta = np.arctan2(u[..., 1], u[..., 0])
    phi = np.arctan2(sp, u[..., 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        theta_dot = (u[..., 0] * ud[..., 1] - u[..., 1] * ud[..., 0]) / (sp * sp)
        phi_dot = -ud[..., 2] / sp
    return theta, phi, theta_dot, phi_dot


def pack_state(q, qd) -> np.ndarray:
    """Internal state (6+6N) from q = [x, y, z, th_1..N, ph_1..N] and qd."""
    q = np.asarray(q, dtype=np.float64)
    qd = np.asarray(qd, dtype=np.float64)
    n_sub = (q.shape[-1] - 3) // 2
    u, ud = unit_vectors(
        q[..., 3 : 3 + n_sub], q[..., 3 + n_sub :], qd[..., 3 : 3 + n_sub], qd[..., 3 + n_sub :]
    )
    tether = np.concatenate([u, ud], axis=-1).reshape(q.shape[:-1] + (6 * n_sub,))
    return np.concatenate([q[..., :3], qd[..., :3], tether], axis=-1)


def unpack_state(y):
    """Inverse of :func:`pack_state`: returns (q, qd) in the paper's angles.

    Angles are returned with theta in (-pi, pi] and phi in [0, pi]; rates are
    inf/nan only where sin(phi) = 0 exactly (use the unit vectors there).
    """
    y = np.asarray(y, dtype=np.float64)
    n_sub = (y.shape[-1] - 6) // 6
    tether = y[..., 6:].reshape(y.shape[:-1] + (n_sub, 6))
    th, ph, thd, phd = angles_from_unit_vectors(tether[..., :3], tether[..., 3:])
    q = np.concatenate([y[..., :3], th, ph], axis=-1)
    qd = np.concatenate([y[..., 3:6], thd, phd], axis=-1)
    return q, qd


def tether_vectors(y):
    """(u, u') arrays of shape (..., N, 3) from the internal state."""
    y = np.asarray(y)
    n_sub = (y.shape[-1] - 6) // 6
    tether = y[..., 6:].reshape(y.shape[:-1] + (n_sub, 6))
    return tether[..., :3], tether[..., 3:]


def _equation_model(equations: str) -> int:
    try:
        return EQUATION_SETS[equations]
    except KeyError:
        raise ValueError(
            f"equations must be one of {sorted(EQUATION_SETS)}, got {equations!r}"
        ) from None


def _prepare(q, qd, l, ld, ldd, mass_ratios, parent_force):
    mu = validate_mass_ratios(mass_ratios)
    n_sub = mu.size
    q = _as_float_array(q, "q")
    qd = _as_float_array(qd, "qd")
    for name, arr in (("q", q), ("qd", qd)):
        if arr.shape != (3 + 2 * n_sub,):
            raise ValueError(
                f"{name} must have length 3 + 2N = {3 + 2 * n_sub} "
                f"([x, y, z, theta_1..N, phi_1..N]), got shape {arr.shape}"
            )
    l, ld, ldd = validate_lengths(l, ld, ldd, n_sub)
    if parent_force is None:
        fp = np.zeros(3)
    else:
        fp = _as_float_array(parent_force, "parent_force")
        if fp.shape != (3,):
            raise ValueError(f"parent_force must have 3 components, got shape {fp.shape}")
    return q, qd, l, ld, ldd, mu, fp, n_sub


def _generalized_to_subforce(q, l, n_sub, generalized_forces):
    """(Q_theta, Q_phi) per tether -> Cartesian tangential force per unit m_i."""
    fsub = np.zeros((n_sub, 3))
    if generalized_forces is None:
        return fsub, np.zeros(n_sub), np.zeros(n_sub)
    qth, qph = (np.asarray(g, dtype=np.float64) for g in generalized_forces)
    if qth.shape != (n_sub,) or qph.shape != (n_sub,):
        raise ValueError(
            f"generalized_forces must be (Q_theta, Q_phi), each of length N = {n_sub}"
        )
    if not (np.all(np.isfinite(qth)) and np.all(np.isfinite(qph))):
        raise ValueError("generalized_forces must be finite")
    th = q[3 : 3 + n_sub]
    ph = q[3 + n_sub :]
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    e_th = np.stack([-st, ct, np.zeros_like(st)], axis=-1)
    e_ph = np.stack([ct * cp, st * cp, -sp], axis=-1)
    fsub = (qth / (l * sp))[:, None] * e_th + (qph / l)[:, None] * e_ph
    return fsub, qth, qph


def _check_not_singular(q, n_sub):
    sp = np.abs(np.sin(q[3 + n_sub :]))
    if np.any(sp < _SIN_PHI_MIN):
        raise ValueError(
            f"phi = {q[3 + n_sub:]} is at a pole (sin(phi) < {_SIN_PHI_MIN}): the spherical "
            "angles are singular there. Use the unit-vector state (pack_state / "
            "formation_rhs), which the propagators integrate and which has no singularity."
        )


def _evaluate(q, qd, l, ld, ldd, mass_ratios, parent_force, equations, generalized_forces):
    q, qd, l, ld, ldd, mu, fp, n_sub = _prepare(q, qd, l, ld, ldd, mass_ratios, parent_force)
    model = _equation_model(equations)
    _check_not_singular(q, n_sub)
    acc = np.empty(3 + 2 * n_sub)
    tens = np.empty(n_sub)
    if model == MODEL_CORRECTED:
        fsub, _, _ = _generalized_to_subforce(q, l, n_sub, generalized_forces)
        y = pack_state(q, qd)
        dy = np.empty_like(y)
        status = formation_rhs(y, l, ld, ldd, mu, fp, fsub, model, dy, tens)
        if status != STATUS_OK:
            raise FloatingPointError(f"right-hand side failed with status {status}")
        acc[:3] = dy[3:6]
        th = q[3 : 3 + n_sub]
        ph = q[3 + n_sub :]
        thd = qd[3 : 3 + n_sub]
        phd = qd[3 + n_sub :]
        st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
        udd = dy[6:].reshape(n_sub, 6)[:, 3:]
        a_t = -st * udd[:, 0] + ct * udd[:, 1]
        a_p = ct * cp * udd[:, 0] + st * cp * udd[:, 1] - sp * udd[:, 2]
        acc[3 : 3 + n_sub] = (a_t - 2.0 * cp * thd * phd) / sp
        acc[3 + n_sub :] = a_p + sp * cp * thd * thd
    else:
        _, qth, qph = _generalized_to_subforce(q, l, n_sub, generalized_forces)
        status = _paper_system(
            q, qd, l, ld, ldd, mu, fp, qth, qph, np.zeros(n_sub), model == MODEL_PAPER, acc, tens
        )
        if status != STATUS_OK:
            raise FloatingPointError(f"printed equations failed with status {status}")
    if not (np.all(np.isfinite(acc)) and np.all(np.isfinite(tens))):
        raise FloatingPointError("accelerations are not finite for this state")
    return acc, tens


def accelerations(
    q,
    qd,
    l,
    ld,
    ldd,
    mass_ratios,
    parent_force=None,
    equations: str = "corrected",
    generalized_forces=None,
) -> np.ndarray:
    """Generalized accelerations q'' of the formation (nondimensional).

    Args:
        q: [x, y, z, theta_1..theta_N, phi_1..phi_N]: parent position in S_L
            (units eps*ell, origin L2) and tether angles [rad] (Eq. 1).
        qd: tau derivative of q (rates in units of n).
        l, ld, ldd: tether lengths (units eps*ell) and their first and second
            tau derivatives, arrays of length N (prescribed, Eqs. 26–27, or from
            the reel actuator).
        mass_ratios: mu_i = m_i/m, length N (m: total mass).
        parent_force: force on the parent, (Q_X, Q_Y, Q_Z) / (m n^2 ell eps)
            (the right side of Eq. 12); default zero.
        equations: "corrected" (default), "paper" (Eq. 12 and Appendix A as
            printed) or "paper-errata" (printed form with the errata).
        generalized_forces: optional (Q_theta, Q_phi), each of length N, in
            units of m_i n^2 ell^2 eps^2 (right sides of Eqs. 13a, 13b).

    Returns:
        q'' with the layout of q.

    Raises:
        ValueError: bad shapes, non-finite values, mu_i <= 0, sum(mu) >= 1,
            l <= 0, an unknown equation set, or phi at a pole (the angles are
            singular there; the propagators use unit vectors and are not).
    """
    acc, _ = _evaluate(q, qd, l, ld, ldd, mass_ratios, parent_force, equations, generalized_forces)
    return acc


def tensions(
    q,
    qd,
    l,
    ld,
    ldd,
    mass_ratios,
    parent_force=None,
    equations: str = "corrected",
    generalized_forces=None,
) -> np.ndarray:
    """Tether tensions T_i / (m_i n^2 eps ell), positive when taut (Eq. 13c, T = -Q_L).

    Same arguments as :func:`accelerations`.  A value <= 0 means the tether
    would have to push: it goes slack and the taut-tether model stops applying
    (see :func:`is_slack`).  Convert to newtons with
    :func:`tensions_newton`.
    """
    _, tens = _evaluate(q, qd, l, ld, ldd, mass_ratios, parent_force, equations, generalized_forces)
    return tens


def tensions_newton(tension_nd, sub_masses_kg) -> np.ndarray:
    """Nondimensional tensions -> newtons: T_i = tau_i * m_i * n^2 * eps * ell."""
    return force_nd_to_newton(np.asarray(tension_nd), np.asarray(sub_masses_kg, dtype=np.float64))


def is_slack(tension_nd) -> np.ndarray:
    """True where a tether's tension is <= 0 (it cannot push: slack)."""
    return np.asarray(tension_nd) <= 0.0


def internal_rhs(y, l, ld, ldd, mass_ratios, parent_force=None, sub_force=None,
                 equations: str = "corrected"):
    """(dy, tensions) for the internal state y (see the module docstring).

    A validated Python entry to :func:`formation_rhs`; ``sub_force`` (N, 3) is
    an external force per unit subsatellite mass acting on the tether
    coordinates only.  Never returns NaN: a failure raises FloatingPointError.
    """
    mu = validate_mass_ratios(mass_ratios)
    n_sub = mu.size
    y = _as_float_array(y, "y")
    if y.shape != (6 + 6 * n_sub,):
        raise ValueError(f"y must have length 6 + 6N = {6 + 6 * n_sub}, got {y.shape}")
    l, ld, ldd = validate_lengths(l, ld, ldd, n_sub)
    fp = np.zeros(3) if parent_force is None else _as_float_array(parent_force, "parent_force")
    fsub = np.zeros((n_sub, 3)) if sub_force is None else _as_float_array(sub_force, "sub_force", 2)
    if fsub.shape != (n_sub, 3):
        raise ValueError(f"sub_force must have shape (N, 3) = ({n_sub}, 3), got {fsub.shape}")
    if fp.shape != (3,):
        raise ValueError(f"parent_force must have 3 components, got shape {fp.shape}")
    dy = np.empty_like(y)
    tens = np.empty(n_sub)
    status = formation_rhs(y, l, ld, ldd, mu, fp, fsub, _equation_model(equations), dy, tens)
    if status != STATUS_OK:
        raise FloatingPointError(f"right-hand side failed with status {status}")
    return dy, tens
