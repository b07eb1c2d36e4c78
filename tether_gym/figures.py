"""The seed paper's Figs. 2-12, recomputed with the physics core: ``write_figures(outdir)``.

One PNG per figure (``fig02.png`` ... ``fig12.png``), subplots laid out as in the paper:

======  ===========================================================================
fig02   parent displacement of the static formation at L2 (x_e; 10/100 km, mu 1/3, 1/1000)
fig03   tether librations of the same static runs (in-plane, out-of-plane phase portraits)
fig04   linear tether law, Eq. (26), lambda_C = +-3e-5 (10 <-> 50 km)
fig05   static linear deployment 10 -> 50 km at L2 (parent, theta, Delta theta, phi)
fig06   static linear retrieval 50 -> 10 km at L2
fig07   stationkeeping (0.2 km, 10 n) on the three Table 1 halos, two periods
fig08   stationkeeping on the northern and southern Genesis halos, two periods
fig09   stationkeeping at mu = 1/3 and 1/1000 on the southern Genesis halo
fig10   exponential tether law, Eq. (27), lambda_e = +-0.3 (50 <-> 500 m)
fig11   exponential deployment 50 -> 500 m at 30 n on the southern Genesis halo
fig12   exponential retrieval 500 -> 50 m at 30 n on the southern Genesis halo
======  ===========================================================================

The initial conditions are those of :mod:`tether_gym.reproduce` (its constants and helpers
are imported, not copied); the runs use the fast compiled propagator. Every title says which
equation set produced it ("corrected equations" or "equations as printed"). On top of the
paper's panels, the halo figures add the parent's distance from the periodic reference orbit
(log scale), which is what "departs from the halo" means quantitatively.
``docs/figures.md`` compares each figure with the paper.

matplotlib is an optional dependency (``pip install -e ".[plots]"``); it is imported lazily
and always with the Agg backend, so this works headless.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tether_gym import reproduction as rep
from tether_gym.physics import eom, halo, integrate, laws, statics, units

#: Equation-set label used in titles.
EQUATION_LABELS = {"corrected": "corrected equations", "paper": "equations as printed"}
#: Resolution of the PNGs (at least 150 dpi, so the README's ~830 px display keeps
#: the legend and panel text legible; a 256-colour palette keeps each file small).
DPI = 150
#: Font sizes [pt]: tick labels, legends and panel titles, axis labels, figure title.
FONT = {"tick": 8, "legend": 8, "title": 9.5, "label": 9, "suptitle": 11.5}
#: Window of the static stationkeeping runs of Figs. 2-3 [tau] (~349 days; the paper gives
#: no window; the L2 saddle e-folds every 1/2.508 tau, so the parent's departure is plain).
STATIC_WINDOW = 6.0
#: Stationkeeping tether length (Sec. IV.B) [m], initial spin [n] and windows [periods].
SK_LENGTH_M = 200.0
SK_SPIN = 10.0
SK_PERIODS = 2  # Figs. 7-8: "about two orbital periods"
SK_PERIODS_MASS = 4  # Fig. 9: the parent departs "after four orbital periods"
#: Output samples per run (downsampled relative to the integrator's steps).
N_STATIC = 2001
N_HALO_SK = 4001


class FiguresUnavailable(ImportError):
    """matplotlib is not installed."""


def _pyplot():
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise FiguresUnavailable(
            'tether_gym.figures needs matplotlib; install it with pip install -e ".[plots]"'
        ) from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"xtick.labelsize": FONT["tick"], "ytick.labelsize": FONT["tick"],
                         "axes.labelsize": FONT["label"], "axes.titlesize": FONT["title"],
                         "legend.fontsize": FONT["legend"], "mathtext.fontset": "dejavusans",
                         "figure.constrained_layout.h_pad": 0.06})
    return plt


# ----------------------------------------------------------------------------------------------
# runs (cached per write_figures call)
# ----------------------------------------------------------------------------------------------
@dataclass
class _Series:
    """Plot-ready series of one run: days, parent position [km], angles [deg], rates [n]."""

    t: np.ndarray  # tau
    days: np.ndarray
    r_km: np.ndarray  # (T, 3) parent position relative to L2
    theta_deg: np.ndarray  # (T, 2) unwrapped; tether 2 starts within 180 deg of tether 1 + 180
    phi_deg: np.ndarray
    theta_rate: np.ndarray  # n
    phi_rate: np.ndarray
    dtheta_deg: np.ndarray  # theta2 - theta1 - 180, wrapped to (-180, 180]
    tension: np.ndarray
    deviation_km: np.ndarray | None = None  # from the periodic reference halo
    t_switch: float | None = None
    t_slack: float | None = None
    x_e_km: float | None = None  # static runs: equilibrium offset of the parent


def _series(tr: integrate.Trajectory, ref: halo.ReferenceHalo | None = None,
            t_switch: float | None = None) -> _Series:
    q, qd = eom.unpack_state(tr.y)
    th = np.unwrap(q[:, 3:5], axis=0)
    # tether 1 starts in [-90, 270) deg, tether 2 within 180 deg of tether 1 + 180 deg
    th[:, 0] -= 2 * math.pi * np.floor((th[0, 0] + math.pi / 2) / (2 * math.pi))
    th[:, 1] -= 2 * math.pi * np.round((th[0, 1] - th[0, 0] - math.pi) / (2 * math.pi))
    dth = np.degrees(np.mod(q[:, 4] - q[:, 3], 2 * math.pi)) - 180.0
    slack = np.flatnonzero(np.any(tr.tension <= 0.0, axis=1))
    return _Series(
        t=tr.t, days=np.asarray(units.tau_to_days(tr.t)), r_km=units.nd_to_km(tr.y[:, :3]),
        theta_deg=np.degrees(th), phi_deg=np.degrees(q[:, 5:7]), theta_rate=qd[:, 3:5],
        phi_rate=qd[:, 5:7], dtheta_deg=dth, tension=tr.tension,
        deviation_km=None if ref is None else ref.position_deviation_km(tr.y[:, :6], tr.t),
        t_switch=t_switch, t_slack=float(tr.t[slack[0]]) if slack.size else None)


class _Runs:
    """Every propagation the figures need, computed once per :func:`write_figures` call."""

    def __init__(self, equations: str, quick: bool):
        self.equations = equations
        self.quick = quick
        self._cache: dict = {}

    def _get(self, key, make: Callable[[], _Series]) -> _Series:
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def _propagate(self, y0, t_eval, law, mu):
        return integrate.propagate_fast(y0, (float(t_eval[0]), float(t_eval[-1])), law, mu,
                                        equations=self.equations, t_eval=t_eval)

    # Figs. 2-3: static formation at L2, constant length
    def static(self, l_km: float, mu_v: float) -> _Series:
        def make():
            l = np.full(2, units.km_to_nd(l_km))
            mu = np.full(2, mu_v)
            x_e = statics.x_e_closed_form(l, mu, "symmetric")
            y0 = rep._formation_state(np.array([x_e, 0.0, 0.0, 0.0, 0.0, 0.0]),
                                      np.radians([5.0, 185.0]), np.radians([85.0, 95.0]),
                                      [0.0, 0.0])
            t_end = 2.0 if self.quick else STATIC_WINDOW
            t_eval = np.linspace(0.0, t_end, 401 if self.quick else N_STATIC)
            s = _series(self._propagate(y0, t_eval, laws.ConstantLength(l), mu))
            s.x_e_km = float(units.nd_to_km(x_e))
            return s

        return self._get(("static", l_km, mu_v), make)

    # Figs. 5-6: reproduce.section_linear's setup
    def linear(self, deploy: bool) -> _Series:
        def make():
            l0_km, l1_km, lam = (10.0, 50.0, 3e-5) if deploy else (50.0, 10.0, -3e-5)
            l0 = np.full(2, units.km_to_nd(l0_km))
            law = laws.LinearLaw(l0, lam, np.full(2, units.km_to_nd(l1_km)))
            x_e = statics.x_e_closed_form(l0, rep.MU_PAPER, "symmetric")
            y0 = rep._formation_state(np.array([x_e, 0.0, 0.0, 0.0, 0.0, 0.0]),
                                      np.radians([5.0, 185.0]), np.radians([85.0, 95.0]),
                                      [0.0, 0.0])
            t_end = rep.LINEAR_WINDOW * rep.LINEAR_TIME_PAPER
            t_eval = np.linspace(0.0, t_end / 3 if self.quick else t_end,
                                 401 if self.quick else rep.N_OUT_LINEAR)
            s = _series(self._propagate(y0, t_eval, law, rep.MU_PAPER),
                        t_switch=float(law.switch_times()[-1]))
            s.x_e_km = float(units.nd_to_km(x_e))
            return s

        return self._get(("linear", deploy), make)

    # Figs. 7-9: stationkeeping, 0.2 km, 10 n, phi 85/95, theta 0/180 (Sec. IV.B)
    def stationkeeping(self, orbit_name: str, mu_v: float, periods: int) -> _Series:
        def make():
            orb = halo.paper_orbit(orbit_name)
            l = np.full(2, units.m_to_nd(SK_LENGTH_M))
            y0 = rep._formation_state(orb.initial_state, [0.0, math.pi],
                                      np.radians([85.0, 95.0]), [SK_SPIN, SK_SPIN])
            n_per = 0.25 if self.quick else periods
            t_eval = np.linspace(0.0, n_per * orb.period,
                                 201 if self.quick else N_HALO_SK * max(1, periods // 2))
            tr = self._propagate(y0, t_eval, laws.ConstantLength(l), np.full(2, mu_v))
            return _series(tr, ref=halo.reference_halo(orb))

        return self._get(("sk", orbit_name, mu_v, periods), make)

    # Figs. 11-12: reproduce._exponential's setup
    def exponential(self, deploy: bool, asymmetry_deg: float = 0.0) -> _Series:
        def make():
            orb = halo.paper_orbit("genesis_south")
            l0_m, l1_m, lam = (50.0, 500.0, 0.3) if deploy else (500.0, 50.0, -0.3)
            law = laws.ExponentialLaw(np.full(2, units.m_to_nd(l0_m)), lam,
                                      np.full(2, units.m_to_nd(l1_m)))
            t_sw = float(law.switch_times()[-1])
            t_end = 1.0 if self.quick else rep.HALO_PERIODS * orb.period
            n_out = 501 if self.quick else rep.N_OUT_EXPONENTIAL
            y0 = rep._formation_state(orb.initial_state,
                                      [0.0, math.pi + math.radians(asymmetry_deg)],
                                      np.radians([85.0, 95.0]), [30.0, 30.0])
            t_eval = np.linspace(0.0, t_end, n_out)
            tr = self._propagate(y0, t_eval, law, rep.MU_PAPER)
            return _series(tr, ref=halo.reference_halo(orb),
                           t_switch=t_sw if t_sw <= t_end else None)

        return self._get(("exp", deploy, asymmetry_deg), make)


# ----------------------------------------------------------------------------------------------
# plotting helpers
# ----------------------------------------------------------------------------------------------
def _title(fig, text: str, equations: str) -> None:
    fig.suptitle(f"{text}\n({EQUATION_LABELS[equations]})", fontsize=FONT["suptitle"])


def _legend(ax, ncol: int = 2, **kw) -> None:
    """The legend below the axes, outside the data."""
    if not ax.get_legend_handles_labels()[0]:
        return
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=ncol, frameon=False,
              fontsize=FONT["legend"], **kw)


def _mark_law(ax, s: _Series) -> None:
    """Dashed line at the end of the length law, dotted red at the first sampled slack and a
    red shade after it (the taut-tether model no longer holds there), each named in the
    panel's legend (once per panel), so that a panel shown alone explains its marks."""
    seen = set(ax.get_legend_handles_labels()[1])
    if s.t_switch is not None:
        label = "end of the length law"
        ax.axvline(units.tau_to_days(s.t_switch), color="0.5", ls="--", lw=0.8,
                   label=None if label in seen else label)
    if s.t_slack is not None:  # beyond it the taut-tether model no longer holds
        label = "first slack"
        ax.axvline(units.tau_to_days(s.t_slack), color="tab:red", ls=":", lw=1.0,
                   label=None if label in seen else label)
        label = "after it: the taut model does not hold"
        ax.axvspan(units.tau_to_days(s.t_slack), ax.get_xlim()[1], color="tab:red",
                   alpha=0.06, lw=0, label=None if label in seen else label)


def _orbit3d(fig, pos, runs: Iterable[tuple[str, _Series]], title: str):
    ax = fig.add_subplot(pos, projection="3d")
    for label, s in runs:
        ax.plot(s.r_km[:, 0] / 1e3, s.r_km[:, 1] / 1e3, s.r_km[:, 2] / 1e3, lw=0.8,
                label=label)
    ax.scatter([0.0], [0.0], [0.0], color="k", s=12, label="L2")
    ax.set_xlabel(r"x [$10^3$ km]", labelpad=6)
    ax.set_ylabel(r"y [$10^3$ km]", labelpad=6)
    ax.set_zlabel(r"z [$10^3$ km]", labelpad=6)
    ax.tick_params(labelsize=7, pad=1)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(_max_n_locator(4))
    # the layout does not count a 3D panel's z label: without room between the columns it
    # runs into the next panel's y label
    engine = fig.get_layout_engine()
    if engine is not None and hasattr(engine, "set"):
        engine.set(wspace=0.12)
    ax.set_title(title)
    _legend(ax, ncol=1)
    return ax


def _max_n_locator(n: int):
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(n)


def _join(label: str, part: str) -> str:
    return f"{label}, {part}" if label else part


def _spin_panel(ax, runs, title="b) in-plane tether angular velocities"):
    for k, (label, s) in enumerate(runs):
        color = f"C{k}"
        ax.plot(s.days, s.theta_rate[:, 0], color=color, lw=0.9, label=_join(label, "tether 1"))
        same = _coincide(s.theta_rate[:, 1], s.theta_rate[:, 0])
        ax.plot(s.days, s.theta_rate[:, 1], color=color, lw=0.9, ls="--",
                label=_join(label, "tether 2" + (" (under tether 1)" if same else "")))
        _mark_law(ax, s)
    ax.set_xlabel("time [days]")
    ax.set_ylabel(r"$\theta_i'$ [n]")
    ax.set_title(title)
    _legend(ax)


def _plain_angles(ax, axis: str = "y") -> None:
    """Degrees as plain numbers: no offset or exponent above an angle axis."""
    from matplotlib.ticker import ScalarFormatter

    fmt = ScalarFormatter(useOffset=False)
    fmt.set_scientific(False)
    (ax.yaxis if axis == "y" else ax.xaxis).set_major_formatter(fmt)


#: a series that changes sign more often than this per plotted curve is drawn as its
#: envelope (a line through thousands of oscillations renders as a solid aliased block)
ENVELOPE_SIGN_CHANGES = 400
ENVELOPE_BINS = 600


def _plot_or_envelope(ax, days, values, **kw) -> None:
    """``values`` over ``days`` as a line, or, if it oscillates faster than the plot can
    show (:data:`ENVELOPE_SIGN_CHANGES`), as its min-max band over :data:`ENVELOPE_BINS`
    equal spans of time (the label says so)."""
    centred = values - np.median(values)
    if np.count_nonzero(np.diff(np.sign(centred)) != 0) <= ENVELOPE_SIGN_CHANGES:
        ax.plot(days, values, lw=0.9, **kw)
        return
    edges = np.linspace(days[0], days[-1], ENVELOPE_BINS + 1)
    idx = np.clip(np.searchsorted(edges, days, side="right") - 1, 0, ENVELOPE_BINS - 1)
    lo = np.full(ENVELOPE_BINS, np.inf)
    hi = np.full(ENVELOPE_BINS, -np.inf)
    np.minimum.at(lo, idx, values)
    np.maximum.at(hi, idx, values)
    keep = np.isfinite(lo)
    mid = 0.5 * (edges[:-1] + edges[1:])
    label = kw.pop("label", "")
    ax.fill_between(mid[keep], lo[keep], hi[keep], lw=0.5, alpha=0.6,
                    label=_join(label, f"min-max over each 1/{ENVELOPE_BINS} of the time"),
                    **kw)


def _dtheta_panel(ax, runs, title=r"c) in-plane relative angle ($\Delta\theta=\theta_2-\theta_1$)"):
    for label, s in runs:
        _plot_or_envelope(ax, s.days, s.dtheta_deg, label=label)
    _mark_law(ax, runs[0][1])  # the law's end and the first run's first slack
    _plain_angles(ax)
    ax.set_xlabel("time [days]")
    ax.set_ylabel(r"$\Delta\theta - 180°$ [deg]")
    ax.set_title(title)
    _legend(ax, ncol=1)


def _phi_portrait(ax, runs, title="d) phase portrait of out-of-plane tether librations",
                  dots: bool = False):
    for k, (label, s) in enumerate(runs):
        for i, ls in ((0, "-"), (1, "--")):
            kw = dict(color=f"C{k + i}" if dots else f"C{k}",
                      label=_join(label, f"tether {i + 1}"))
            if dots:
                ax.plot(s.phi_deg[::2, i], s.phi_rate[::2, i], ls="none", marker=".", ms=0.5,
                        **kw)
            else:
                ax.plot(s.phi_deg[:, i], s.phi_rate[:, i], ls=ls, lw=0.7, **kw)
    _plain_angles(ax, "x")
    ax.set_xlabel(r"$\phi_i$ [deg]")
    ax.set_ylabel(r"$\phi_i'$ [n]")
    ax.set_title(title)
    _legend(ax, markerscale=15)


def _coincide(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two curves are the same at plotting resolution (0.2 % of their range)."""
    span = max(float(np.ptp(a)), float(np.ptp(b)), 1e-300)
    return bool(np.max(np.abs(a - b)) < 2e-3 * span)


def _theta_portrait(ax, runs, title="phase portrait of in-plane tether librations"):
    for k, (label, s) in enumerate(runs):
        ax.plot(s.theta_deg[:, 0], s.theta_rate[:, 0], color=f"C{k}", lw=0.8,
                label=_join(label, r"$\theta_1$"))
        same = (_coincide(s.theta_deg[:, 1] - 180.0, s.theta_deg[:, 0])
                and _coincide(s.theta_rate[:, 1], s.theta_rate[:, 0]))
        ax.plot(s.theta_deg[:, 1] - 180.0, s.theta_rate[:, 1], color=f"C{k}", lw=0.8, ls="--",
                label=_join(label, r"$\theta_2 - 180°$" + (r" (under $\theta_1$)" if same
                                                             else "")))
    ax.set_xlabel(r"$\theta_1$, $\theta_2 - 180°$ [deg]")
    ax.set_ylabel(r"$\theta_i'$ [n]")
    ax.set_title(title)
    _legend(ax)


def _deviation_panel(ax, runs, title, periods_tau=None):
    for label, s in runs:
        d = np.where(s.deviation_km > 0, s.deviation_km, np.nan)
        ax.semilogy(s.days, d, lw=0.9, label=label)
        _mark_law(ax, s)
    if periods_tau is not None:
        for m in periods_tau:
            ax.axvline(units.tau_to_days(m), color="0.85", lw=0.6, zorder=0)
    ax.set_xlabel("time [days]")
    ax.set_ylabel("distance from reference halo [km]")
    ax.set_title(title)
    if any(label for label, _ in runs):
        _legend(ax)


# ----------------------------------------------------------------------------------------------
# the figures
# ----------------------------------------------------------------------------------------------
def _fig02(plt, runs: _Runs):
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.0), layout="constrained")
    cases = ((axes[0], r"a) displacement under different tether lengths ($\mu = 1/3$)",
              ((100.0, 1 / 3, "L = 100 km"), (10.0, 1 / 3, "L = 10 km"))),
             (axes[1], "b) displacement under different mass ratios (L = 10 km)",
              ((10.0, 1 / 3, r"$\mu = 1/3$"), (10.0, 1e-3, r"$\mu = 1/1000$"))))
    for ax, title, spec in cases:
        for l_km, mu_v, label in spec:
            s = runs.static(l_km, mu_v)
            ax.semilogy(s.days, np.where(s.r_km[:, 0] > 0, s.r_km[:, 0], np.nan), lw=1.0,
                        label=f"{label}: x ($x_e$ = {s.x_e_km:.3g} km)")
            ax.axhline(s.x_e_km, color=ax.lines[-1].get_color(), lw=0.6, ls=":")
        ax.set_xlabel("time [days]")
        ax.set_ylabel("parent x from L2 [km] (log)")
        ax.set_title(title)
        _legend(ax)
    _title(fig, r"Fig. 2  Parent satellite stability of static formations (start at $x_e$, "
           r"$\theta$ = 5°/185°, $\phi$ = 85°/95°; dotted: $x_e$)", runs.equations)
    return fig


def _fig03(plt, runs: _Runs):
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.0), layout="constrained")
    spec = ((100.0, 1 / 3, r"L = 100 km, $\mu = 1/3$"), (10.0, 1 / 3, r"L = 10 km, $\mu = 1/3$"),
            (10.0, 1e-3, r"L = 10 km, $\mu = 1/1000$"))
    series = [(label, runs.static(l, m)) for l, m, label in spec]
    _theta_portrait(axes[0], series, "a) phase portrait of in-plane tether librations")
    _phi_portrait(axes[1], series, "b) phase portrait of out-of-plane tether librations")
    _title(fig, "Fig. 3  Attitude stability of static formations (the runs of Fig. 2)",
           runs.equations)
    return fig


def _law_figure(plt, runs: _Runs, linear: bool):
    fig, ax = plt.subplots(figsize=(8, 5.2), layout="constrained")
    if linear:
        cases = ((10.0, 50.0, 3e-5), (50.0, 10.0, -3e-5))
        to_nd, from_nd, unit = units.km_to_nd, units.nd_to_km, "km"
    else:
        cases = ((50.0, 500.0, 0.3), (500.0, 50.0, -0.3))
        to_nd, from_nd, unit = units.m_to_nd, units.nd_to_m, "m"
    t_max = 0.0
    for l0, l1, lam in cases:
        cls = laws.LinearLaw if linear else laws.ExponentialLaw
        law = cls(np.full(2, to_nd(l0)), lam, np.full(2, to_nd(l1)))
        t_sw = float(law.switch_times()[-1])
        t_max = max(t_max, 1.5 * t_sw)
        t = np.linspace(0.0, 1.5 * t_sw, 300)
        lengths = np.array([law.evaluate(tt)[0][0] for tt in t])
        name = "deployment" if lam > 0 else "retrieval"
        sym = r"\lambda_C" if linear else r"\lambda_e"
        ax.plot(units.tau_to_days(t), from_nd(lengths), lw=1.2,
                label=fr"{name}, ${sym} = {lam:+g}$: {l0:g} → {l1:g} {unit} in "
                fr"{t_sw:.4f} $\tau$ ({units.tau_to_days(t_sw):.1f} d)")
        ax.axvline(units.tau_to_days(t_sw), color="0.6", ls="--", lw=0.7)
    ax.set_xlabel("time [days]")
    ax.set_ylabel(f"tether length [{unit}]")
    _legend(ax)
    if linear:
        text = r"Fig. 4  Linear tether law, Eq. (26), $\lambda_C = \pm 3\times10^{-5}$"
    else:
        text = r"Fig. 10  Exponential tether law, Eq. (27), $\lambda_e = \pm 0.3$"
    fig.suptitle(text + "\n(kinematic law; the same for both equation sets)",
                 fontsize=FONT["suptitle"])
    return fig


def _fig04(plt, runs):
    return _law_figure(plt, runs, linear=True)


def _fig10(plt, runs):
    return _law_figure(plt, runs, linear=False)


def _linear_figure(plt, runs: _Runs, deploy: bool):
    s = runs.linear(deploy)
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5), layout="constrained")
    ax = axes[0, 0]
    for k, c in enumerate("xyz"):
        ax.plot(s.days, s.r_km[:, k] - s.r_km[0, k], lw=1.0, label=f"${c} - {c}(0)$")
    _mark_law(ax, s)
    ax.set_xlabel("time [days]")
    ax.set_ylabel("parent displacement [km]")
    ax.set_title("a) displacement of parent satellite")
    _legend(ax)
    _theta_portrait(axes[0, 1], [("", s)], "b) phase portrait of in-plane tether librations")
    _dtheta_panel(axes[1, 0], [(f"max |Δθ-180°| = {np.abs(s.dtheta_deg).max():.3g}°", s)])
    _phi_portrait(axes[1, 1], [("", s)])
    name = "deployment 10 → 50 km" if deploy else "retrieval 50 → 10 km"
    lam = "3" if deploy else "-3"
    _title(fig, f"Fig. {5 if deploy else 6}  Static {name} at L2 under the linear law "
           fr"($\lambda_C = {lam}\times10^{{-5}}$; dashed: end of law)", runs.equations)
    return fig


def _fig05(plt, runs):
    return _linear_figure(plt, runs, deploy=True)


def _fig06(plt, runs):
    return _linear_figure(plt, runs, deploy=False)


def _stationkeeping_figure(plt, runs: _Runs, series, orbit_title: str, periods_tau, text):
    fig = plt.figure(figsize=(15, 10), layout="constrained")
    _orbit3d(fig, 231, series, orbit_title)
    _spin_panel(fig.add_subplot(232), series)
    _dtheta_panel(fig.add_subplot(233), series)
    _phi_portrait(fig.add_subplot(234), series)
    _deviation_panel(fig.add_subplot(235), series,
                     "(added) parent distance from the periodic reference halo",
                     periods_tau)
    ax = fig.add_subplot(236)
    for label, s in series:
        ax.plot(s.days, s.phi_deg[:, 0] - 90.0, lw=0.6, label=f"{label}, tether 1")
    ax.set_xlabel("time [days]")
    _plain_angles(ax)
    ax.set_ylabel(r"$\phi_1 - 90°$ [deg]")
    ax.set_title("(added) out-of-plane angle vs time")
    _legend(ax)
    _title(fig, text, runs.equations)
    return fig


def _fig07(plt, runs: _Runs):
    series = []
    for printed in halo.TABLE1:
        label = f"$A_z$ = {printed.az_km_nominal:,.0f} km"
        series.append((label, runs.stationkeeping(printed.name, 1 / 3, SK_PERIODS)))
    t_per = halo.paper_orbit(halo.TABLE1[0].name).period
    return _stationkeeping_figure(
        plt, runs, series, "a) three halo orbits about Sun-Earth L2",
        t_per * np.arange(1, SK_PERIODS + 1),
        f"Fig. 7  Stationkeeping on the Table 1 halos ({SK_LENGTH_M:g} m, $\\mu = 1/3$, "
        f"$\\theta'(0)$ = {SK_SPIN:g} n, $\\phi$ = 85°/95°; grey lines: whole halo periods)")


def _fig08(plt, runs: _Runs):
    series = [("northern", runs.stationkeeping("genesis_north", 1 / 3, SK_PERIODS)),
              ("southern", runs.stationkeeping("genesis_south", 1 / 3, SK_PERIODS))]
    t_per = halo.paper_orbit("genesis_south").period
    return _stationkeeping_figure(
        plt, runs, series, "a) northern and southern Genesis halo orbits",
        t_per * np.arange(1, SK_PERIODS + 1),
        f"Fig. 8  Stationkeeping on the northern/southern Genesis halos ({SK_LENGTH_M:g} m, "
        f"$\\mu = 1/3$, $\\theta'(0)$ = {SK_SPIN:g} n; grey lines: whole halo periods)")


def _fig09(plt, runs: _Runs):
    series = [(r"$\mu = 1/3$", runs.stationkeeping("genesis_south", 1 / 3, SK_PERIODS_MASS)),
              (r"$\mu = 1/1000$",
               runs.stationkeeping("genesis_south", 1e-3, SK_PERIODS_MASS))]
    t_per = halo.paper_orbit("genesis_south").period
    return _stationkeeping_figure(
        plt, runs, series, f"a) southern Genesis halo, {SK_PERIODS_MASS} periods",
        t_per * np.arange(1, SK_PERIODS_MASS + 1),
        f"Fig. 9  Stationkeeping at different mass ratios on the southern Genesis halo "
        f"({SK_LENGTH_M:g} m, $\\theta'(0)$ = {SK_SPIN:g} n; grey lines: whole halo periods;\n"
        r"where only the $\mu = 1/1000$ curve shows, the $\mu = 1/3$ one lies under it)")


def _exponential_figure(plt, runs: _Runs, deploy: bool):
    s = runs.exponential(deploy)
    t_per = halo.paper_orbit("genesis_south").period
    fig = plt.figure(figsize=(15, 10), layout="constrained")
    name = "deployment" if deploy else "retrieval"
    _orbit3d(fig, 231, [(f"parent, {name}", s)],
             f"a) southern Genesis halo, parent orbit over {rep.HALO_PERIODS}T")
    ax = fig.add_subplot(232)
    _spin_panel(ax, [("", s)])
    dtheta_runs = [(f"symmetric start: max |Δθ-180°| = {np.abs(s.dtheta_deg).max():.3g}°", s)]
    if deploy:  # the asymmetry instability: the symmetric start hides it
        for delta in rep.ASYMMETRY_DEG:
            a = runs.exponential(deploy, delta)
            before = a.t <= (a.t_slack if a.t_slack is not None else a.t[-1])
            peak = np.abs(a.dtheta_deg[before]).max()
            dtheta_runs.append((f"Δθ(0) - 180° = {delta:g}°: max {peak:.3g}° before the first "
                                "slack", a))
    _dtheta_panel(fig.add_subplot(233), dtheta_runs)
    _phi_portrait(fig.add_subplot(234), [("", s)], dots=not deploy)
    _deviation_panel(fig.add_subplot(235), [("", s)],
                     "(added) parent distance from the periodic reference halo",
                     t_per * np.arange(1, rep.HALO_PERIODS + 1))
    ax = fig.add_subplot(236)
    n_kg = units.force_nd_to_newton(s.tension[:, 0], rep.SUB_MASS_KG)
    ax.plot(s.days, n_kg, lw=0.6, label="tether 1")
    _mark_law(ax, s)
    if deploy:
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_yscale("symlog", linthresh=1e-10)
    else:
        ax.set_yscale("log")
    ax.set_xlabel("time [days]")
    ax.set_ylabel(f"tension [N] ($m_i$ = {rep.SUB_MASS_KG:g} kg assumed)")
    slack = (f";\nfirst slack at {units.tau_to_days(s.t_slack):.0f} d (red dotted: the taut "
             "model ends there)" if s.t_slack is not None else "; never slack")
    ax.set_title("(added) tether tension" + slack)
    _legend(ax)
    lam = "+0.3" if deploy else "-0.3"
    l0, l1 = ("50", "500") if deploy else ("500", "50")
    _title(fig, f"Fig. {11 if deploy else 12}  Exponential {name} {l0} → {l1} m "
           fr"($\lambda_e = {lam}$) at 30 n on the southern Genesis halo (dashed: end of law)",
           runs.equations)
    return fig


def _fig11(plt, runs):
    return _exponential_figure(plt, runs, deploy=True)


def _fig12(plt, runs):
    return _exponential_figure(plt, runs, deploy=False)


#: Figure name -> builder(pyplot, runs) -> matplotlib Figure.
FIGURES: dict[str, Callable] = {
    "fig02": _fig02, "fig03": _fig03, "fig04": _fig04, "fig05": _fig05, "fig06": _fig06,
    "fig07": _fig07, "fig08": _fig08, "fig09": _fig09, "fig10": _fig10, "fig11": _fig11,
    "fig12": _fig12,
}


def _normalize(name) -> str:
    text = str(name).strip().lower()
    if text.endswith(".png"):
        text = text[:-4]
    digits = text[3:] if text.startswith("fig") else text
    if digits.isdigit():
        text = f"fig{int(digits):02d}"
    if text not in FIGURES:
        raise ValueError(f"unknown figure {name!r}; choose from {', '.join(FIGURES)}")
    return text


#: Panels also written on their own, as ``figNN_<letter>.png`` (letters in the order the
#: panels are added, a = the first), for the README: a 15-inch figure shown at the README's
#: ~830 px has its 8 pt text at ~6 px, a single panel (~5 inches, <= 830 px at 150 dpi) is
#: shown at its own size, so its text stays at 8 pt x 150/72 ~ 17 px, above the README's
#: 16 px.  The panels the README's sentences are about.
README_PANELS = {"fig06": "c", "fig08": "d", "fig11": "bcdf", "fig12": "bd"}


def _save_panels(fig, path: Path, letters: str) -> list[Path]:
    """Each panel in ``letters`` cropped from ``fig`` (its title, labels and legend
    included) as ``<stem>_<letter>.png`` beside ``path``."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = fig.axes
    out = []
    for letter in letters:
        ax = axes[ord(letter) - ord("a")]
        box = ax.get_tightbbox(renderer).transformed(fig.dpi_scale_trans.inverted())
        target = path.with_name(f"{path.stem}_{letter}.png")
        _save_png(fig, target, bbox=box.padded(0.08))
        out.append(target)
    return out


def _save_png(fig, path: Path, bbox=None) -> None:
    """Save at :data:`DPI`, reduced to a 256-colour palette when Pillow is there (4x smaller),
    and the same as a vector PDF beside it (``<stem>.pdf``); ``bbox`` (inches) saves that
    region only.  Both are written to a temporary name and renamed over the target."""
    from tether_gym.io import atomic_path

    with atomic_path(path.with_suffix(".pdf")) as tmp_pdf:
        fig.savefig(tmp_pdf, format="pdf", bbox_inches=bbox,
                    metadata={"CreationDate": None, "ModDate": None})
    buf = io.BytesIO()
    fig.savefig(buf, dpi=DPI, format="png", bbox_inches=bbox)
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow is a matplotlib dependency
        path.write_bytes(buf.getvalue())
        return
    buf.seek(0)
    with Image.open(buf) as img:
        pal = img.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
        tmp = path.with_suffix(".png.tmp")
        pal.save(tmp, format="PNG", optimize=True)
    tmp.replace(path)


def write_figures(outdir, equations: str = "corrected", figures=None,
                  quick: bool = False) -> list[Path]:
    """Compute and write the paper's Figs. 2-12 as PNGs, each with a PDF beside it; returns
    the PNG paths written.

    Args:
        outdir: directory for ``figNN.png`` (created if needed), and the single panels of
            :data:`README_PANELS` as ``figNN_<letter>.png``.
        equations: "corrected" (the Lagrangian's equations) or "paper" (as printed).
        figures: names to write ("fig04", "4", 4, ...); default all of :data:`FIGURES`.
        quick: short spans and few samples (for tests; the plots are then not the paper's).

    Raises:
        ValueError: unknown figure name or equation set.
        FiguresUnavailable: matplotlib is not installed.
    """
    if equations not in EQUATION_LABELS:
        raise ValueError(f"equations must be one of {sorted(EQUATION_LABELS)}, "
                         f"got {equations!r}")
    names = list(FIGURES) if figures is None else [_normalize(f) for f in figures]
    plt = _pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    runs = _Runs(equations, bool(quick))
    paths = []
    for name in dict.fromkeys(names):
        fig = FIGURES[name](plt, runs)
        path = outdir / f"{name}.png"
        try:
            _save_png(fig, path)
            paths.append(path)
            paths += _save_panels(fig, path, README_PANELS.get(name, ""))
        finally:
            plt.close(fig)
    return paths
