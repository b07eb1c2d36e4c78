"""The seed paper's numbers, quantity by quantity (the command line is
:mod:`tether_gym.reproduce`: ``python -m tether_gym.reproduce``).

Prints one table per section, with the columns *quantity | paper value | this model | note*:

=============  ==========================================================================
key            section
=============  ==========================================================================
units          scales and SI conversions (Eqs. 10-11), reconfiguration times (26-27)
halo           Table 1 and the Genesis orbits: printed vs corrected, monodromy
statics        x_e of the static formation: Eqs. (22)-(23) vs the full equations' root
modes          libration frequencies about the static equilibrium, L2 saddle
retrieval      exponential retrieval 500 -> 50 m on the southern Genesis halo (Fig. 12)
deployment     exponential deployment 50 -> 500 m on the same halo (Fig. 11)
linear         static linear-law deployment / retrieval 10 <-> 50 km at L2 (Figs. 5-6)
srp            (added) solar radiation pressure: sizes, and the formations' first slack
=============  ==========================================================================

"paper value" is what the paper prints (or, where it prints nothing, the referee notes'
value, marked "notes:"); "this model" is computed here with the chosen equation set
(``--equations corrected``, the Lagrangian's equations, default; or ``paper``, Eq. 12 and
Appendix A exactly as printed) and propagator (the fast compiled DOP853 by default,
``--reference`` for scipy's DOP853 at rtol 1e-13).

Programmatic use: :func:`compute_all` returns a list of :class:`Section` (rows plus a
``values`` dict of raw numbers for tests); :func:`render` formats them.
"""

from __future__ import annotations

import math
import textwrap
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from tether_gym.physics import eom, halo, integrate, laws, srp, statics, units

#: Progress callback of :func:`compute_all`: ``progress(label, fraction_done)``.
ProgressFn = Callable[[str, float], None]

#: Subsatellite mass assumed for tensions in newtons (the paper gives no masses).
SUB_MASS_KG = 100.0
#: Mass ratios of the paper's three-satellite formation (Sec. III.C, IV.C).
MU_PAPER = np.array([1.0 / 3.0, 1.0 / 3.0])
#: Reconfiguration time the paper prints for the linear law (Sec. III.C) [tau].
LINEAR_TIME_PAPER = 0.8909
#: Window of the static linear-law runs, in multiples of LINEAR_TIME_PAPER.
LINEAR_WINDOW = 3.0
#: Extra time after the exponential law's switch is covered anyway: the runs span 4 T (Figs.
#: 11a, 12a show "4T"), which is well past the switch at 7.6753 tau (2.53 T).
HALO_PERIODS = 4
#: Output samples of the exponential runs (phi librates once per tether revolution; at
#: 3000 n a revolution is 2e-3 tau, so the extremes are sampled many times over the run).
N_OUT_EXPONENTIAL = 20001
#: Asymmetric starts of the deployment (theta_2(0) = pi + delta) [deg]: Fig. 11c's instability.
ASYMMETRY_DEG = (0.1, 1.0)
N_OUT_LINEAR = 6001


@dataclass
class Row:
    """One line of the table (all cells already formatted)."""

    quantity: str
    paper: str
    model: str
    note: str = ""


@dataclass
class Section:
    """A titled group of rows; ``values`` holds raw numbers (for tests and scripts)."""

    key: str
    title: str
    rows: list[Row]
    intro: str = ""
    values: dict = field(default_factory=dict)


@dataclass
class _Config:
    equations: str = "corrected"
    reference: bool = False
    progress: ProgressFn | None = None


# ----------------------------------------------------------------------------------------------
# formatting helpers
# ----------------------------------------------------------------------------------------------
def _g(x, sig: int = 5) -> str:
    """A number with ``sig`` significant digits (general format)."""
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{sig}g}"


def _deg(x_rad) -> float:
    return float(np.degrees(x_rad))


def _failed(reason: BaseException | str) -> str:
    text = str(reason).strip().splitlines()[0] if str(reason).strip() else type(reason).__name__
    return f"failed: {text}"


# ----------------------------------------------------------------------------------------------
# propagation wrapper (fast or reference, with progress)
# ----------------------------------------------------------------------------------------------
@dataclass
class _Run:
    t: np.ndarray
    y: np.ndarray
    tension: np.ndarray
    slack_times: list | None  # reference propagator's event times; None for the fast one
    cpu_s: float


def _propagate(cfg: _Config, label: str, y0, t_eval, law, mu, sub_force=None) -> _Run:
    """Propagate over [t_eval[0], t_eval[-1]] with the configured propagator.

    The reference propagator is run in chunks of the output grid so that progress can be
    shown (solve_ivp restarts at every chunk boundary; its accuracy is unaffected).
    """
    t_eval = np.asarray(t_eval, dtype=np.float64)
    t0, t1 = float(t_eval[0]), float(t_eval[-1])
    report = None
    if cfg.progress is not None:
        progress = cfg.progress

        def report(frac):
            progress(label, float(frac))

    start = time.perf_counter()
    if not cfg.reference:
        tr = integrate.propagate_fast(y0, (t0, t1), law, mu, equations=cfg.equations,
                                      t_eval=t_eval, progress=report, sub_force=sub_force)
        run = _Run(tr.t, tr.y, tr.tension, None, time.perf_counter() - start)
    else:
        n_chunks = min(100, t_eval.size - 1)
        edges = np.unique(np.linspace(0, t_eval.size - 1, n_chunks + 1).astype(int))
        ys, tens, slack = [y0[None, :]], [], []
        y = np.asarray(y0, dtype=np.float64)
        first = True
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            te = t_eval[a : b + 1]
            tr = integrate.propagate_reference(y, (te[0], te[-1]), law, mu,
                                               equations=cfg.equations, t_eval=te,
                                               detect_slack=True, sub_force=sub_force)
            if first:
                tens.append(tr.tension[:1])
                first = False
            ys.append(tr.y[1:])
            tens.append(tr.tension[1:])
            slack.extend(tr.slack_times)
            y = tr.y[-1].copy()
            if report is not None:
                report((te[-1] - t0) / max(t1 - t0, 1e-300))
        run = _Run(t_eval, np.concatenate(ys), np.concatenate(tens), sorted(set(slack)),
                   time.perf_counter() - start)
    if cfg.progress is not None:
        cfg.progress(label, 1.0)
    return run


def _formation_state(parent6, theta, phi, theta_dot, phi_dot=(0.0, 0.0)) -> np.ndarray:
    q = np.concatenate([parent6[:3], theta, phi])
    qd = np.concatenate([parent6[3:], theta_dot, phi_dot])
    return eom.pack_state(q, qd)


def _first_slack(run: _Run):
    """(first slack time or None, fraction of samples slack, 'how' string)."""
    slack = np.any(run.tension <= 0.0, axis=1)
    frac = float(np.mean(slack))
    if run.slack_times is not None:
        crossings = [t for t in run.slack_times if t > run.t[0]]
        if crossings:
            return float(crossings[0]), frac, "zero-crossing event of the reference propagator"
        if slack.any():
            return float(run.t[np.argmax(slack)]), frac, "first sampled T <= 0"
        return None, frac, ""
    if slack.any():
        dt = float(np.max(np.diff(run.t)))
        k = int(np.argmax(slack))
        return float(run.t[k]), frac, f"first sampled T <= 0 (samples every {dt:.1e} tau)"
    return None, frac, ""


# ----------------------------------------------------------------------------------------------
# 1. units
# ----------------------------------------------------------------------------------------------
def section_units(cfg: _Config) -> Section:
    """Scales, SI conversions and the reconfiguration times of Eqs. (26)-(27)."""
    lin = laws.LinearLaw(np.full(2, units.km_to_nd(10.0)), 3e-5, np.full(2, units.km_to_nd(50.0)))
    t_lin = float(lin.switch_times()[-1])
    exp_law = laws.ExponentialLaw(np.full(2, units.m_to_nd(50.0)), 0.3,
                                  np.full(2, units.m_to_nd(500.0)))
    t_exp = float(exp_law.switch_times()[-1])
    d_lin = float(units.tau_to_days(t_lin))
    d_exp = float(units.tau_to_days(t_exp))
    rows = [
        Row("n [rad/s]", "1.99099e-7", _g(units.N_RAD_S, 6), "paper, after Eq. (5)"),
        Row("ell = (mu_E/n^2)^(1/3) [km]", "-", f"{units.ELL_M / 1e3:,.2f}",
            "notes: 2,158,406.33 km (mu_E = 398600.4418 km^3/s^2)"),
        Row("eps = (1/3)^(1/3)", "(1/3)^(1/3)", f"{units.EPS:.9f}", "Sec. III.A"),
        Row("eps*ell, length unit [km]", "-", f"{units.LENGTH_UNIT_M / 1e3:,.2f}",
            "notes: 1,496,555.36 km; also the Earth-L2 distance"),
        Row("1 day [tau]", "-", f"{units.TAU_PER_DAY:.10f}", "notes: 0.0172021536"),
        Row("1 tau [days]", "-", f"{1.0 / units.TAU_PER_DAY:.4f}", "notes: 58.13 days"),
        Row("velocity unit eps*ell*n [m/s]", "-", f"{units.VELOCITY_UNIT_M_S:.4f}",
            "notes: 297.96 m/s"),
        Row("acceleration unit eps*ell*n^2 [m/s^2]", "-", _g(units.ACCELERATION_UNIT_M_S2, 5),
            "notes: 5.93e-5; tension unit is m_i times this"),
        Row("200 m tether [eps*ell]", "-", _g(units.m_to_nd(200.0), 5), "notes: 1.34e-7"),
        Row("linear law 10->50 km, lambda_C=3e-5: time", "0.8909 tau (51.6 d)",
            f"{t_lin:.4f} tau ({d_lin:.2f} d)",
            f"notes: 51.8 d is right; 0.8909 tau is {units.tau_to_days(0.8909):.2f} d, so the "
            "paper's '51.6 days' is a slip"),
        Row("exponential 50->500 m, lambda_e=0.3: time", "7.6753 tau (446 d)",
            f"{t_exp:.4f} tau ({d_exp:.1f} d)", "ln(10)/0.3; same for retrieval at -0.3"),
    ]
    return Section("units", "1. Units and reconfiguration times", rows,
                   values={"t_linear": t_lin, "days_linear": d_lin, "t_exp": t_exp,
                           "days_exp": d_exp})


# ----------------------------------------------------------------------------------------------
# 2. halo orbits
# ----------------------------------------------------------------------------------------------
def section_halo(cfg: _Config) -> Section:
    """Table 1 and the Genesis orbits: printed initial conditions vs the corrected orbits."""
    rows = []
    values = {}
    for printed in (*halo.TABLE1, halo.GENESIS_NORTH, halo.GENESIS_SOUTH):
        orb = halo.paper_orbit(printed.name)
        name = (f"Table 1 A_z={printed.az_km_nominal / 1e3:.0f}e3 km"
                if printed.az_km_nominal is not None else printed.name.replace("_", " "))
        lam = orb.largest_eigenvalue
        efold_days = orb.period_days / math.log(lam)
        rows += [
            Row(f"{name}: x(0)", f"{printed.x0:.6f}", f"{orb.x0:.9f}",
                f"diff {orb.x0 - printed.x0:+.1e}; z(0) = {printed.z0:+.6f} held fixed"),
            Row(f"{name}: y'(0)", f"{printed.vy0:.6f}", f"{orb.vy0:.9f}",
                f"diff {orb.vy0 - printed.vy0:+.1e}"),
            Row(f"{name}: T [days]", f"{printed.period_days:.3f}", f"{orb.period_days:.4f}",
                f"diff {orb.period_days - printed.period_days:+.4f} d"
                + ("; printed value looks truncated" if printed.az_km_nominal is None else "")),
        ]
        if printed.az_km_nominal is not None:
            rows.append(Row(f"{name}: A_z [km]", f"{printed.az_km_nominal:,.0f}",
                            f"{orb.az_km:,.0f}", "model: true max |z| (the label is nominal)"))
        rows.append(Row(f"{name}: largest monodromy eigenvalue", "-", _g(lam, 5),
                        f"notes: order 1e3 per period; e-folds every {efold_days:.1f} d "
                        f"(T/{orb.period_days / efold_days:.1f})"))
        values[printed.name] = {"x0": orb.x0, "vy0": orb.vy0, "period_days": orb.period_days,
                                "largest_eigenvalue": lam}
    return Section("halo", "2. Halo orbits (Table 1, Genesis/SOHO)", rows,
                   intro="Corrector holds z(0) fixed and corrects x(0), y'(0) (physics notes).",
                   values=values)


# ----------------------------------------------------------------------------------------------
# 3. x_e of the static formation
# ----------------------------------------------------------------------------------------------
def _x_e_root(lengths, mu, equations: str) -> float:
    """x_e from the full equations of the chosen set (x'' = 0 on the collinear configuration)."""
    return float(statics.equilibrium(lengths, mu, equations))


def _len_str(x_nd) -> str:
    m = float(units.nd_to_m(x_nd))
    if abs(m) < 1.0:
        return f"{m * 100:.3g} cm"
    if abs(m) < 1e3:
        return f"{m:.3g} m"
    return f"{m / 1e3:.4g} km"


def section_statics(cfg: _Config) -> Section:
    """x_e: Eq. (23) and Eq. (22) (printed, corrected) vs the root of the full equations."""
    rows = []
    values = {}
    eqname = cfg.equations
    for l_km, mu_v, fig in ((10.0, 1 / 3, "Fig. 2a,b"), (100.0, 1 / 3, "Fig. 2a"),
                            (10.0, 1 / 1000, "Fig. 2b"), (100.0, 1 / 1000, "")):
        l = np.full(2, units.km_to_nd(l_km))
        mu = np.full(2, mu_v)
        eq23 = statics.x_e_closed_form(l, mu, "symmetric")
        p22 = statics.x_e_closed_form(l, mu, "printed")
        c22 = statics.x_e_closed_form(l, mu, "corrected")
        mu_s = "1/3" if mu_v > 0.1 else "1/1000"
        try:
            root = _x_e_root(l, mu, eqname)
            model = f"{root:.6e} (root)"
            rel = (root - eq23) / eq23
            floor = 1e-16 / abs(eq23)
            note = (f"= {_len_str(eq23)} from L2; root/Eq.23 - 1 = {rel:+.1e} (double-precision "
                    f"floor of the root ~{floor:.0e}); Eq.22 printed/corrected agree to "
                    f"{max(abs(p22 - eq23), abs(c22 - eq23)) / eq23:.0e}")
        except (FloatingPointError, ValueError, RuntimeError) as exc:
            root = math.nan
            model = _failed(exc)
            note = ""
        rows.append(Row(f"x_e, L={l_km:g} km, mu={mu_s}" + (f" ({fig})" if fig else ""),
                        f"{eq23:.6e} (Eq. 23)", model, note))
        values[(l_km, mu_s)] = {"eq23": eq23, "root": root}
    # one asymmetric case: Eq. (22) as printed is wrong for unequal lengths / masses
    l = np.array([units.km_to_nd(10.0), units.km_to_nd(30.0)])
    mu = np.array([1 / 3, 1 / 6])
    p22 = statics.x_e_closed_form(l, mu, "printed")
    c22 = statics.x_e_closed_form(l, mu, "corrected")
    case = "L=10/30 km, mu=1/3,1/6"
    roots = {}
    for eqs in ("corrected", "paper"):
        try:
            roots[eqs] = _x_e_root(l, mu, eqs)
        except (FloatingPointError, ValueError, RuntimeError) as exc:
            roots[eqs] = exc
    rc = roots["corrected"]
    rp = roots["paper"]

    def _cell(r):
        return f"{r:.6e}" if isinstance(r, float) else _failed(r)

    rows += [
        Row(f"x_e, {case}: Eq. (22) printed", f"{p22:.6e}", _cell(rc) + " (root, corrected)",
            "printed Eq. (22) has the wrong sign and size: [1+2C1] in (19) should be -[3+2C1]"),
        Row(f"x_e, {case}: Eq. (22) corrected", "(notes)", f"{c22:.6e}",
            f"corrected closed form; root/closed - 1 = {rc / c22 - 1:+.1e}"
            if isinstance(rc, float) else ""),
        Row(f"x_e, {case}: root of printed Eq. (12)", f"{p22:.6e} (Eq. 22)", _cell(rp),
            "the printed equations' own root agrees with neither: (14)-(16) inherit the "
            "Appendix A sign error, and (19) adds another"),
    ]
    values["asymmetric"] = {"printed_22": p22, "corrected_22": c22, "root_corrected": rc,
                            "root_paper": rp}
    return Section("statics", "3. Equilibrium x_e of the static formation (Eqs. 19-23)", rows,
                   intro=f"Rows marked 'root' solve x''=0 of the {eqname} equations on the "
                   "collinear configuration (theta=0,pi; phi=pi/2). Units eps*ell.",
                   values=values)


# ----------------------------------------------------------------------------------------------
# 4. normal modes
# ----------------------------------------------------------------------------------------------
def _normal_modes(lengths, mu, equations: str) -> statics.NormalModes:
    """statics.normal_modes for the chosen equation set."""
    return statics.normal_modes(lengths, mu, equations=equations)


def section_modes(cfg: _Config) -> Section:
    """Libration frequencies about the static equilibrium, all modes, and the L2 saddle."""
    w_in, w_out = statics.rigid_tether_frequencies_paper()
    saddle = math.sqrt(1.0 + math.sqrt(28.0))
    planar = math.sqrt(math.sqrt(28.0) - 1.0)
    rows = []
    values = {}
    for mu_v, mu_s in ((1 / 3, "1/3"), (1 / 1000, "1/1000")):
        l = np.full(2, units.km_to_nd(10.0))
        mu = np.full(2, mu_v)
        tag = f"L=10 km, mu={mu_s}"
        try:
            nm = _normal_modes(l, mu, cfg.equations)
        except (FloatingPointError, ValueError, RuntimeError) as exc:
            rows.append(Row(f"normal modes, {tag}", "-", _failed(exc), ""))
            continue
        f = nm.frequencies
        f_in = float(f[np.argmin(np.abs(f - w_in))])
        f_out = float(f[np.argmin(np.abs(f - w_out))])
        mu_p = 1.0 - mu.sum()
        v_in, v_out = math.sqrt(12 + 18 * mu_v / mu_p), math.sqrt(13 + 18 * mu_v / mu_p)
        pos = nm.real_eigenvalues[nm.real_eigenvalues > 0]
        lam = float(pos[0]) if pos.size else math.nan
        rows += [
            Row(f"in-plane rigid libration, {tag}", "3.46 n ([23]: 3.43 n)", f"{f_in:.5f} n",
                f"sqrt(3+3 C1) = sqrt(12) = {w_in:.5f} (C1 = 3 at x_e -> 0)"),
            Row(f"out-of-plane rigid libration, {tag}", "3.60 n ([23]: 3.58 n)",
                f"{f_out:.5f} n",
                f"sqrt(4+3 C1) = sqrt(13) = {w_out:.5f}: rounds to 3.61, the paper truncates"),
            Row(f"all oscillation frequencies, {tag}", "(two quoted)",
                " ".join(f"{v:.4f}" for v in f),
                f"2 = parent vertical; {planar:.4f} = parent in-plane centre sqrt(sqrt28-1); "
                "rigid sqrt12, sqrt13; the other two are the V-shaped tether modes with parent "
                f"recoil (corrected equations: sqrt(12+18 mu/mu_P) = {v_in:.4f}, "
                f"sqrt(13+18 mu/mu_P) = {v_out:.4f})"),
            Row(f"L2 saddle eigenvalue, {tag}", f"+-sqrt(1+sqrt28) = +-{saddle:.5f}",
                f"+-{lam:.5f}", "Hill's L2 in-plane saddle; the tethers shift it negligibly "
                "(finite-difference Jacobian, ~1e-6)"),
        ]
        values[mu_s] = {"frequencies": f, "in_plane": f_in, "out_of_plane": f_out,
                        "saddle": lam}
    return Section("modes", "4. Libration frequencies about the static equilibrium (Eqs. 24-25)",
                   rows, intro="Eigenvalues of the Jacobian of the full "
                   f"{cfg.equations} equations at x_e (units of n).", values=values)


# ----------------------------------------------------------------------------------------------
# 5-6. exponential reconfiguration on the southern Genesis halo
# ----------------------------------------------------------------------------------------------
def _exponential(cfg: _Config, deploy: bool) -> Section:
    orb = halo.paper_orbit("genesis_south")
    ref = halo.reference_halo(orb)
    l0_m, l1_m, lam = (50.0, 500.0, 0.3) if deploy else (500.0, 50.0, -0.3)
    law = laws.ExponentialLaw(np.full(2, units.m_to_nd(l0_m)), lam,
                              np.full(2, units.m_to_nd(l1_m)))
    t_sw = float(law.switch_times()[-1])
    t_end = HALO_PERIODS * orb.period
    marks = orb.period * np.arange(1, HALO_PERIODS + 1)
    t_eval = np.unique(np.concatenate([np.linspace(0.0, t_end, N_OUT_EXPONENTIAL), [t_sw],
                                       marks]))
    spin0 = 30.0
    y0 = _formation_state(orb.initial_state, [0.0, math.pi], np.radians([85.0, 95.0]),
                          [spin0, spin0])
    key = "deployment" if deploy else "retrieval"
    title = (f"{5 + deploy}. Exponential {key} {l0_m:g} -> {l1_m:g} m on the southern Genesis "
             f"halo (Fig. {11 if deploy else 12})")
    intro = (f"mu=1/3,1/3; theta=0,pi; phi=85,95 deg; theta'=30 n; lambda_e={lam:+g}; the law "
             f"switches at {t_sw:.4f} tau ({units.tau_to_days(t_sw):.1f} d) and the run "
             f"continues at constant length to {HALO_PERIODS} T = {t_end:.4f} tau "
             f"({units.tau_to_days(t_end):.0f} d), the window of Fig. {11 if deploy else 12}a; "
             f"{t_eval.size} output samples. Tensions for m_i = {SUB_MASS_KG:g} kg (assumed).")
    label = f"{key} ({cfg.equations})"
    try:
        run = _propagate(cfg, label, y0, t_eval, law, MU_PAPER)
    except FloatingPointError as exc:
        rows = [Row(q, "-", _failed(exc), "") for q in
                ("spin at the end", "phi range", "tension", "slack", "parent deviation")]
        return Section(key, title, rows, intro=intro, values={"failed": str(exc)})
    q, qd = eom.unpack_state(run.y)
    spin = qd[:, 3:5]
    phi = q[:, 5:7]
    dtheta = np.degrees(np.mod(q[:, 4] - q[:, 3], 2 * math.pi)) - 180.0
    k_sw = int(np.searchsorted(run.t, t_sw))
    during = run.t <= t_sw
    estimate = (spin0 + 1.0) * (l0_m / l1_m) ** 2 - 1.0
    spin_sw = spin[k_sw]
    spin_end = spin[-1]
    phi_dev = np.degrees(np.abs(phi - math.pi / 2))
    phi_lo, phi_hi = _deg(phi[during].min()), _deg(phi[during].max())
    phi_lo_all, phi_hi_all = _deg(phi.min()), _deg(phi.max())
    t_min, t_max = float(run.tension.min()), float(run.tension.max())
    newton = units.force_nd_to_newton(np.array([t_min, t_max]), SUB_MASS_KG)
    t_slack, frac_slack, how = _first_slack(run)
    dev_km = ref.position_deviation_km(run.y[:, :6], run.t)
    dev_marks = [float(dev_km[np.searchsorted(run.t, m)]) for m in marks]
    dev_sw = float(dev_km[k_sw])
    growth = [b / a for a, b in zip(dev_marks[:-1], dev_marks[1:], strict=True) if a > 0]

    def spins(s):
        return f"{s[0]:.1f} / {s[1]:.1f} n"

    rows = [
        Row("spin theta1'/theta2' at end of the law",
            "falls to zero (Fig. 11b)" if deploy else "about 3000 n (Fig. 12b)",
            spins(spin_sw),
            f"angular-momentum estimate (30+1)(l0/l1)^2 - 1 = {estimate:.4g} n; inertial "
            f"spin theta'+1: model {spin_sw.mean() + 1:.4g}, estimate {estimate + 1:.4g}"
            + ("" if deploy else f" (ratio {(spin_sw.mean() + 1) / (estimate + 1):.3f})")),
        Row(f"spin at {HALO_PERIODS} T (constant length after the law)",
            "-" if deploy else "remains ~3000 n", spins(spin_end), "instantaneous values"),
    ]
    if deploy:
        neg = np.flatnonzero(np.any(spin <= 0.0, axis=1))
        rows.append(Row("spin first reaches zero", "during deployment",
                        f"{units.tau_to_days(run.t[neg[0]]):.1f} d" if neg.size else "never",
                        f"min spin {spin.min():.2f} n; deployment ends at "
                        f"{units.tau_to_days(t_sw):.1f} d"))
    rows += [
        Row("phi range during the law [deg]",
            "plane lost (Fig. 11d)" if deploy else "90 +- 6 (Fig. 12d)",
            f"{phi_lo:.2f} .. {phi_hi:.2f}",
            f"max |phi - 90| = {phi_dev[during].max():.2f} deg (initial 5)"),
        Row(f"phi range over {HALO_PERIODS} T [deg]", "-", f"{phi_lo_all:.2f} .. {phi_hi_all:.2f}",
            f"max |phi - 90| = {phi_dev.max():.2f} deg"),
        Row("max |Delta theta - 180| [deg]",
            "configuration lost (Fig. 11c)" if deploy else "small excursion (Fig. 12c)",
            _g(np.abs(dtheta).max(), 3), "Delta theta = theta2 - theta1 over the whole run"),
        Row("tension min / max [m_i n^2 eps ell]", "-", f"{_g(t_min, 4)} / {_g(t_max, 4)}",
            "sampled at the output times"),
        Row(f"tension min / max [N], m_i = {SUB_MASS_KG:g} kg", "-",
            f"{_g(newton[0], 4)} / {_g(newton[1], 4)}", "m_i assumed (paper gives no masses)"),
        Row("tether goes slack (T <= 0)",
            "'likely to experience difficulties with slack tethers'" if deploy else "-",
            (f"yes, first at {units.tau_to_days(t_slack):.2f} d ({t_slack:.4f} tau)"
             if t_slack is not None else "no"),
            (f"{how}; before the law ends ({units.tau_to_days(t_sw):.1f} d) "
             if t_slack is not None and t_slack < t_sw else f"{how}; " if how else "")
            + (f"slack in {100 * frac_slack:.1f}% of samples; the taut model keeps "
               "integrating (results after the first slack are outside its validity)"
               if t_slack is not None else f"min T = {_g(t_min, 3)} > 0")),
        Row("parent deviation from reference halo, end of law", "-", f"{dev_sw:.4g} km",
            "phase-indexed periodic reference orbit (halo.reference_halo)"),
        Row(f"parent deviation at 1..{HALO_PERIODS} T [km]",
            "leaves the halo after ~4 periods (Fig. %sa)" % (11 if deploy else 12),
            " ".join(_g(d, 3) for d in dev_marks),
            "growth per period " + " ".join(_g(g, 3) for g in growth)
            + f" (monodromy eigenvalue {orb.largest_eigenvalue:.0f})"),
    ]
    asym = {}
    if deploy:
        # Fig. 11c: the collinear pair in the low-spin phase amplifies an asymmetry of the
        # start (the symmetric start keeps Delta theta at 180 deg by symmetry)
        for delta in ASYMMETRY_DEG:
            y_a = _formation_state(orb.initial_state, [0.0, math.pi + math.radians(delta)],
                                   np.radians([85.0, 95.0]), [spin0, spin0])
            try:
                run_a = _propagate(cfg, f"{label}, dtheta0 {delta:g} deg", y_a, t_eval, law,
                                   MU_PAPER)
            except FloatingPointError as exc:
                rows.append(Row(f"max |Delta theta - 180| from a {delta:g} deg asymmetric start",
                                "-", _failed(exc), ""))
                continue
            qa, _ = eom.unpack_state(run_a.y)
            dth = np.abs(np.degrees(np.mod(qa[:, 4] - qa[:, 3], 2 * math.pi)) - 180.0)
            t_sl, _, _ = _first_slack(run_a)
            before = run_a.t <= (t_sl if t_sl is not None else run_a.t[-1])
            asym[delta] = {"before_slack_deg": float(dth[before].max()),
                           "whole_run_deg": float(dth.max()), "slack_time": t_sl}
            rows.append(Row(
                f"max |Delta theta - 180| from a {delta:g} deg asymmetric start [deg]",
                "configuration lost (Fig. 11c)",
                f"{_g(dth[before].max(), 3)} before the first slack",
                f"x{dth[before].max() / delta:.3g} the start; {_g(dth.max(), 3)} over the "
                f"whole run; first slack "
                + (f"at {units.tau_to_days(t_sl):.0f} d" if t_sl is not None else "never")))
    values = {
        "dtheta_asymmetric": asym,
        "spin_end_of_law": spin_sw.tolist(),
        "spin_end": float(spin_sw.mean()),
        "spin_final": spin_end.tolist(),
        "spin_estimate": estimate,
        "phi_range_deg": (phi_lo, phi_hi),
        "phi_max_dev_deg": float(phi_dev[during].max()),
        "phi_max_dev_all_deg": float(phi_dev.max()),
        "dtheta_max_deg": float(np.abs(dtheta).max()),
        "tension_min": t_min,
        "tension_max": t_max,
        "slack_time": t_slack,
        "slack_fraction": frac_slack,
        "deviation_end_of_law_km": dev_sw,
        "deviation_periods_km": dev_marks,
        "t_switch": t_sw,
        "wall_s": run.cpu_s,
    }
    return Section(key, title, rows, intro=intro, values=values)


def section_retrieval(cfg: _Config) -> Section:
    """Exponential retrieval (lambda_e = -0.3, 500 -> 50 m, 30 n) on the southern Genesis halo."""
    return _exponential(cfg, deploy=False)


def section_deployment(cfg: _Config) -> Section:
    """Exponential deployment (lambda_e = +0.3, 50 -> 500 m, 30 n) on the southern Genesis halo."""
    return _exponential(cfg, deploy=True)


# ----------------------------------------------------------------------------------------------
# 7. static linear-law runs at L2
# ----------------------------------------------------------------------------------------------
def section_linear(cfg: _Config) -> Section:
    """Static linear-law deployment and retrieval 10 <-> 50 km at L2 (Sec. III.C, Figs. 5-6)."""
    t_end = LINEAR_WINDOW * LINEAR_TIME_PAPER
    t_eval = np.linspace(0.0, t_end, N_OUT_LINEAR)
    rows = []
    values = {}
    for deploy in (True, False):
        l0_km, l1_km, lam = (10.0, 50.0, 3e-5) if deploy else (50.0, 10.0, -3e-5)
        key = "deployment" if deploy else "retrieval"
        l0 = np.full(2, units.km_to_nd(l0_km))
        law = laws.LinearLaw(l0, lam, np.full(2, units.km_to_nd(l1_km)))
        t_sw = float(law.switch_times()[-1])
        x_e = statics.x_e_closed_form(l0, MU_PAPER, "symmetric")
        parent = np.array([x_e, 0.0, 0.0, 0.0, 0.0, 0.0])
        y0 = _formation_state(parent, np.radians([5.0, 185.0]), np.radians([85.0, 95.0]),
                              [0.0, 0.0])
        tag = f"{key} {l0_km:g}->{l1_km:g} km"
        try:
            run = _propagate(cfg, f"linear {key} ({cfg.equations})", y0, t_eval, law, MU_PAPER)
        except FloatingPointError as exc:
            rows.append(Row(f"{tag}: all quantities", "-", _failed(exc), ""))
            values[key] = {"failed": str(exc)}
            continue
        q, _ = eom.unpack_state(run.y)
        dtheta = np.degrees(np.mod(q[:, 4] - q[:, 3], 2 * math.pi)) - 180.0
        k_dt = int(np.argmax(np.abs(dtheta)))
        phi_dev = np.degrees(np.abs(q[:, 5:7] - math.pi / 2))
        exc_km = units.nd_to_km(run.y[:, :3] - run.y[0, :3])
        exc_max = np.abs(exc_km).max(axis=0)
        t_slack, _, _ = _first_slack(run)
        if deploy:
            p_dth, p_phi = "small (Fig. 5c)", "stable (Fig. 5d)"
            p_exc = "-x and +y after some days, very small z (Fig. 5a)"
        else:
            p_dth, p_phi = "+-6 (Fig. 6c)", "too large to stay planar (Fig. 6d)"
            p_exc = "all three axes, larger than deployment (Fig. 6a)"
        if deploy:
            notes_dth = "notes: collinear start stays collinear with the corrected equations"
        else:
            notes_dth = ("notes: corrected equations keep it to a few thousandths of a degree; "
                         "the printed ones reproduce Fig. 6c")
        at_end = " (end of window)" if k_dt == run.t.size - 1 else ""
        rows += [
            Row(f"{tag}: max |Delta theta - 180| [deg]", p_dth, _g(np.abs(dtheta).max(), 4),
                f"reached at {run.t[k_dt]:.3f} tau{at_end}; " + notes_dth),
            Row(f"{tag}: max |phi - 90| [deg]", p_phi, f"{phi_dev.max():.2f}",
                "initial offset 5 deg"),
            Row(f"{tag}: parent max |excursion| x,y,z [km]", p_exc,
                " ".join(_g(v, 3) for v in exc_max),
                "final displacement " + " ".join(f"{v:+.3g}" for v in exc_km[-1]) + " km"),
            Row(f"{tag}: min tension [m_i n^2 eps ell]", "slack 'likely' (Sec. III.C)",
                _g(run.tension.min(), 4),
                f"slack first at {t_slack:.4f} tau" if t_slack is not None else "no slack"),
        ]
        values[key] = {"dtheta_max_deg": float(np.abs(dtheta).max()),
                       "phi_max_dev_deg": float(phi_dev.max()),
                       "excursion_max_km": exc_max.tolist(),
                       "excursion_final_km": exc_km[-1].tolist(),
                       "tension_min": float(run.tension.min()), "t_switch": t_sw}
    intro = (f"mu=1/3,1/3; parent at x_e (Eq. 23) at rest; theta=5,185 deg, phi=85,95 deg, "
             f"rates 0; lambda_C=+-3e-5; window {LINEAR_WINDOW:g} x {LINEAR_TIME_PAPER} = "
             f"{t_end:.4f} tau ({units.tau_to_days(t_end):.0f} d), the law switching at "
             f"{LINEAR_TIME_PAPER} tau; {N_OUT_LINEAR} output samples.")
    return Section("linear", "7. Static linear-law reconfiguration at L2 (Sec. III.C)", rows,
                   intro=intro, values=values)


# ----------------------------------------------------------------------------------------------
# 8. solar radiation pressure (not in the paper)
# ----------------------------------------------------------------------------------------------
#: The bodies of the SRP section: 1 m^2 per 100 kg, C_r 1.3 (a diffuse, partly absorbing
#: surface); subsatellite 2 carries this much more area (its area-to-mass difference).
SRP_AREA_M2 = 1.0
SRP_REFLECTIVITY = 1.3
SRP_DIFFERENCES = (0.01, 0.1)


def section_srp(cfg: _Config) -> Section:
    """Solar radiation pressure on the paper's formations: sizes, and the runs of Figs. 7-8
    (station-keeping), 11 and 12 with a differential SRP."""
    a_m_s2 = float(srp.accelerations_m_s2(SRP_AREA_M2, SUB_MASS_KG, SRP_REFLECTIVITY))
    a_nd = float(srp.to_nd(a_m_s2))
    thrust_m_s2 = 1e-7 / (3 * SUB_MASS_KG)  # the env's 1e-7 N on the 300 kg formation
    shift_km = units.nd_to_m(srp.equilibrium_shift(a_nd)) / 1e3
    rows = [
        Row("radiation pressure at L2 [N/m^2]", "-", _g(srp.PRESSURE_L2_N_M2, 4),
            "1361 W/m^2 / c at 1.01 AU"),
        Row(f"SRP acceleration, {SRP_AREA_M2:g} m^2 per {SUB_MASS_KG:g} kg, C_r "
            f"{SRP_REFLECTIVITY:g} [m/s^2]", "-", _g(a_m_s2, 3),
            f"{a_m_s2 / thrust_m_s2:.0f}x the env's 1e-7 N thrust on 300 kg"),
        Row("shift of the static equilibrium (common mode) [km]", "-", _g(shift_km, 4),
            "-a/U_xx, U_xx = 9: toward the Earth; the formation's mean SRP needs an "
            "SRP-displaced halo (the env's srp_include_mean)"),
    ]
    values: dict = {"a_m_s2": a_m_s2, "shift_km": shift_km, "runs": {}}
    for diff in SRP_DIFFERENCES:
        da = diff * a_m_s2
        need = {length: srp.spin_to_carry(da, length) for length in (50.0, 200.0, 500.0)}
        rows.append(Row(f"spin that carries a {100 * diff:g} % area-to-mass difference [n]",
                        "-", " / ".join(f"{v:.3g}" for v in need.values()),
                        f"at 50 / 200 / 500 m: l (theta'+1)^2 n^2 = {_g(da, 3)} m/s^2 "
                        "(below it the differential SRP can unload a tether)"))
        values[f"spin_needed_{diff:g}"] = need
    orb = halo.paper_orbit("genesis_south")
    runs = {
        "station-keeping 200 m, 10 n, 2 T (Figs. 7-8)":
            (laws.ConstantLength(np.full(2, units.m_to_nd(200.0))), 10.0, 2 * orb.period),
        "retrieval 500 -> 50 m, 30 n (Fig. 12)":
            (laws.ExponentialLaw(np.full(2, units.m_to_nd(500.0)), -0.3,
                                 np.full(2, units.m_to_nd(50.0))), 30.0, None),
        "deployment 50 -> 500 m, 30 n (Fig. 11)":
            (laws.ExponentialLaw(np.full(2, units.m_to_nd(50.0)), 0.3,
                                 np.full(2, units.m_to_nd(500.0))), 30.0, None),
    }
    for name, (law, spin, t_end) in runs.items():
        if t_end is None:
            t_end = float(law.switch_times()[-1])
        t_eval = np.linspace(0.0, t_end, 8001)
        y0 = _formation_state(orb.initial_state, [0.0, math.pi], np.radians([85.0, 95.0]),
                              [spin, spin])
        found = []
        for diff in (0.0, *SRP_DIFFERENCES):
            a_sub = np.array([a_nd, a_nd * (1.0 + diff)])
            _, fsub = srp.differential_forces(a_nd, a_sub, MU_PAPER)
            label = f"SRP {name.split()[0]}, +{100 * diff:g} %"
            try:
                run = _propagate(cfg, label, y0, t_eval, law, MU_PAPER, sub_force=fsub)
            except FloatingPointError as exc:
                found.append((diff, None, _failed(exc)))
                continue
            t_sl, _, _ = _first_slack(run)
            found.append((diff, t_sl, f"{units.tau_to_days(t_sl):.0f} d" if t_sl is not None
                          else "never"))
        values["runs"][name] = {d: t for d, t, _ in found}
        rows.append(Row(f"{name}: first slack, A/m difference 0 / "
                        + " / ".join(f"{100 * d:g}" for d in SRP_DIFFERENCES) + " %",
                        "-", " / ".join(text for _, _, text in found),
                        f"differential SRP only; to {units.tau_to_days(t_end):.0f} d"))
    intro = ("Not in the paper. Cannonball SRP per body (tether_gym.physics.srp), the "
             "formation's mean removed (its common mode moves only the centre of mass; "
             "tests/physics/test_srp.py), subsatellite 2 with the stated extra area.")
    return Section("srp", "8. Solar radiation pressure on the paper's formations (added)", rows,
                   intro=intro, values=values)


# ----------------------------------------------------------------------------------------------
# assembly, rendering, CLI
# ----------------------------------------------------------------------------------------------
SECTIONS: dict[str, Callable[[_Config], Section]] = {
    "units": section_units,
    "halo": section_halo,
    "statics": section_statics,
    "modes": section_modes,
    "retrieval": section_retrieval,
    "deployment": section_deployment,
    "linear": section_linear,
    "srp": section_srp,
}

PROPAGATORS = {
    False: f"fast compiled DOP853 (integrate.propagate_fast, rtol {integrate.DEFAULT_RTOL:g}, "
           f"atol {integrate.DEFAULT_ATOL:g})",
    True: "reference scipy DOP853 (integrate.propagate_reference, rtol 1e-13, atol 1e-15)",
}

EQUATIONS = {
    "corrected": "corrected (the Lagrangian's equations, Eqs. 4-8; Appendix A errata applied)",
    "paper": "paper (Eq. 12 with Appendix A exactly as printed, Eqs. 13a-c)",
}


def compute_all(equations: str = "corrected", reference: bool = False,
                progress: ProgressFn | None = None,
                sections: Sequence[str] | None = None) -> list[Section]:
    """Compute the sections (all by default, in table order).

    Args:
        equations: "corrected" or "paper".
        reference: use the scipy reference propagator instead of the fast one.
        progress: optional ``progress(label, fraction_done)`` for the long runs.
        sections: keys of :data:`SECTIONS` to compute (order of the table kept).
    """
    if equations not in EQUATIONS:
        raise ValueError(f"equations must be one of {sorted(EQUATIONS)}, got {equations!r}")
    keys = list(SECTIONS) if sections is None else list(sections)
    unknown = [k for k in keys if k not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown sections {unknown}; choose from {list(SECTIONS)}")
    cfg = _Config(equations=equations, reference=bool(reference), progress=progress)
    return [SECTIONS[k](cfg) for k in SECTIONS if k in keys]


def _wrap(text: str, width: int) -> list[str]:
    return textwrap.wrap(text, width) or [""]


def render(sections: Sequence[Section], equations: str = "corrected",
           reference: bool = False) -> str:
    """Plain-text tables, one per section, under a header naming equations and propagator."""
    caps = (44, 30, 30, 62)
    headers = ("quantity", "paper value", "this model", "note")
    out = [
        "Reproduction of the seed paper (variable-length tethered formations near L2)",
        f"equations:  {EQUATIONS[equations]}",
        f"propagator: {PROPAGATORS[bool(reference)]}",
        "",
    ]
    for sec in sections:
        cells = [(r.quantity, r.paper, r.model, r.note) for r in sec.rows]
        widths = [min(cap, max([len(h)] + [len(c[i]) for c in cells]))
                  for i, (cap, h) in enumerate(zip(caps, headers, strict=True))]
        out.append(f"== {sec.title} ==")
        if sec.intro:
            out.extend(_wrap(sec.intro, sum(widths) + 9))
        out.append(" | ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)))
        out.append("-+-".join("-" * w for w in widths))
        for c in cells:
            wrapped = [_wrap(text, w) for text, w in zip(c, widths, strict=True)]
            for k in range(max(len(w) for w in wrapped)):
                line = " | ".join((w[k] if k < len(w) else "").ljust(wd)
                                  for w, wd in zip(wrapped, widths, strict=True))
                out.append(line.rstrip())
        out.append("")
    return "\n".join(out)
