"""Rerun recordings of episodes (``.rrd`` files, rerun-sdk 0.41).

Two entry points share one recorder (:class:`EpisodeRecorder`):

- :class:`RecordEpisodes`, a wrapper shaped like gymnasium's ``RecordVideo``: it writes
  ``<folder>/<name_prefix>-episode-<k>.rrd`` for every episode ``k`` (counted from 0 at each
  ``reset``) that ``episode_trigger(k)`` selects, when the episode ends (or at the next
  ``reset`` / ``close`` if it is cut short);
- :func:`record_episode`, which runs one episode of a policy and writes it to a given path
  (``train.py`` and ``tether-gym replay`` use it).

While an episode is recorded the wrapper only keeps references to each step's ``info`` dict and
a copy of the physics state; everything is sent in columns (``send_columns``) when the
episode ends.  An episode that is not recorded costs one attribute test per step.  Each file is
written to a temporary name beside the target and renamed over it only when complete
(:func:`tether_gym.io.atomic_path`), and carries a blueprint, so ``rerun episode.rrd`` opens
with the orbit, the formation, the events and a grid of the time series laid out.

Timelines: ``day`` (the default in the viewer when the control interval is a whole number of
days, as on the halo tasks: a sequence, the mission day of each sample, so the plots' time
axes read in days; :func:`day_index`), ``step`` (the default otherwise: a sequence, 0 for the
state after ``reset``, k after the k-th action; Play runs an episode in about
:data:`PLAY_SECONDS`) and ``mission_time`` (a rerun *duration* timeline, stored in seconds
from ``info["time_days"]``, rounded to whole microseconds). The event texts give the time in
days. Only the panels that apply to the task are laid out (:func:`task_panels`: no spin panel
for a static formation; at the L2 point the reference distance is titled as one from the
equilibrium), and the orbit camera frames the reference and the parent's path together, at
least 1 km across (:data:`ORBIT_FLOOR_KM`), in 1000 km on a halo and in km at the L2 point.
Every time series spans the whole episode; each tether is named "tether k" (1-based) and has
one colour (:data:`TETHER_COLORS`) in every plot and both 3D views. Series are in units that
read as plain numbers; the unit is in the entity name and the plot title:

===========================================  ===============================================
entity path                                  what
===========================================  ===============================================
``/orbit/reference``                         the reference orbit [1000 km or km] (static)
``/orbit/parent_trail``                      the parent's path up to the time cursor
``/orbit/parent``                            the parent's position at each step
``/orbit/L2``, ``/orbit/earth_direction``    L2 (dark point) and an arrow along -x, to Earth
``/orbit/scale``                             a labelled scale bar [km]
``/formation/parent``                        the parent, the origin of the frame [m] (static)
``/formation/subsatellites``                 l_i u_i of every subsatellite ("sub k") [m]
``/formation/tethers``                       parent -> subsatellite segments [m]
``/formation/spin_plane``                    circle of the longest length, x-y plane, labelled
``/formation/scale``, ``/formation/axes``    a labelled scale bar [m]; the x, y, z axes (in
                                             the view's units: the longest length now is 1)
``/series/tether_length_m/tether_k``         length of tether k [m]
``/series/tether_length_m/schedule``         the task's scheduled length [m] (per tether,
                                             ``schedule_k``, if they differ); goal-
                                             conditioned tasks: ``goal_k``, the goal's
``/series/tether_spin_nmean/goal``            goal-conditioned tasks: the goal spin [n] and
                                             its band (``goal_band_upper``/``_lower``)
``/series/<quantity>/success_limit*``        the success criterion's limits as lines (plane,
                                             spacing, reference distance, spin at the end)
``/series/reel_rate_m_per_day/tether_k``     reel rate of tether k [m/day]
``/series/tension_nanonewton/tether_k``      tension of tether k [nN]
``/series/tether_spin_nmean/tether_k``       in-plane spin theta'_k [n]; ``.../mean``
``/series/phi_deviation_deg/tether_k``       out-of-plane angle phi_k - 90 [deg]
``/series/spacing_error_deg/tether_k``       in-plane spacing error [deg]
``/series/halo_deviation_km``                parent's distance from the reference halo [km]
``/series/thrust_nanonewton``                parent thrust magnitude [nN]
``/series/delta_v_mm_per_s``                 Delta-v spent so far [mm/s]
``/series/reward/shaping/<term>``            the per-step shaping terms (steps 1...T)
``/series/reward/events/<term>``             alive, success and termination (steps 1...T)
``/series/return``                           the return so far (steps 1...T)
``/series/governor_engaged``                  1 on a step the tension governor limited a reel
``/series/cost``                             the step's constraint cost (``info["cost"]``)
``/events/story``                            the start, waypoints reached or missed, slack,
                                             the governor's spells (:func:`episode_story`)
``/events/termination``                      the end and the env's verdict: success, or each
                                             failed criterion (``success_failures``)
===========================================  ===============================================

Series are float64: the ``info`` values times the display factor (:data:`TETHER_SERIES`,
:data:`SCALAR_SERIES`).  The geometry comes from the env's state (``env.unwrapped.state``:
parent position ``y[:3]`` in units of :data:`tether_gym.physics.units.LENGTH_UNIT_M`, tether
unit vectors ``y[6+6i:9+6i]``) and the lengths ``info["tether_length_m"]``; the formation is
drawn in the parent frame (S_L axes, origin at the parent).
:mod:`tether_gym.screenshot` renders a recording in the web viewer to a PNG.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from tether_gym.envs import core
from tether_gym.envs.render import nice_length
from tether_gym.io import atomic_path
from tether_gym.physics import units
from tether_gym.registration import resolve_env_id, short_name

__all__ = ["APP_ID", "EpisodeRecorder", "Predictor", "RecordEpisodes", "blueprint",
           "record_episode", "resolve_env_id", "short_name"]

#: rerun application id of every recording written here
APP_ID = "tether_gym"
#: position unit of the ``/orbit`` entities [km] on a halo; an orbit that spans less than
#: :data:`ORBIT_SMALL_KM` (a formation at the L2 point) is drawn in km (a 3D view cannot
#: frame a scene of a few thousandths of a unit)
ORBIT_UNIT_KM = 1000.0
ORBIT_SMALL_KM = 100.0
#: distance from L2 to the Earth [km] (x = -1 in units of eps * ell)
EARTH_DISTANCE_KM = units.LENGTH_UNIT_M / 1000.0
_SECONDS_PER_DAY = 86_400.0

#: one colour per tether, the same in every plot and both 3D views (matplotlib's tab10)
TETHER_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                 (148, 103, 189), (140, 86, 75), (227, 119, 194), (127, 127, 127))
#: colours of the parent and of the formation-wide series (mean spin, thrust, ...)
PARENT_COLOR = (20, 20, 20)
MEAN_COLOR = (90, 90, 90)

#: per-tether series: info key -> (entity name with its display unit, factor from the info's
#: SI value, plot title).  Units are chosen so the values read as plain numbers: reel rates of
#: 1e-4 m/s are 8.64 m/day, tensions of 1e-7 N are 100 nN.
TETHER_SERIES = {
    "tether_length_m": ("tether_length_m", 1.0, "tether length [m]"),
    "tether_rate_m_s": ("reel_rate_m_per_day", _SECONDS_PER_DAY, "reel rate [m/day]"),
    "tension_newton": ("tension_nanonewton", 1e9, "tension [nN]"),
    "tether_spin_nmean": ("tether_spin_nmean", 1.0, "in-plane spin θ' [n]"),
    "phi_deviation_deg": ("phi_deviation_deg", 1.0, "out of plane φ − 90° [deg]"),
    "spacing_error_deg": ("spacing_error_deg", 1.0, "spacing error [deg]"),
}
#: formation-wide series: info key -> (entity name, factor, plot title)
SCALAR_SERIES = {
    "halo_deviation_km": ("halo_deviation_km", 1.0, "distance from the halo [km]", "distance"),
    "thrust_newton": ("thrust_nanonewton", 1e9, "parent thrust [nN]", "thrust"),
    "delta_v_m_s": ("delta_v_mm_per_s", 1e3, "Δv spent [mm/s]", "Δv"),
}
#: reward terms plotted apart from the shaping terms (they are 10-1000 times larger)
REWARD_EVENTS = ("alive", "termination", "success")
#: the orbit camera's smallest extent [km]: a formation at the L2 point stays within
#: metres of it, and a camera sized from that track alone shows nothing
ORBIT_FLOOR_KM = 1.0
#: wall-clock seconds an episode takes when Play is pressed (the time panel's frame rate)
PLAY_SECONDS = 20.0
#: a success limit is drawn as a line when the data reaches this share of it (a line far
#: above the data would flatten it); the panel's title always names it
LIMIT_SHOWN_FROM = 0.1
#: the threshold lines' colour (success limits, the schedule)
LIMIT_COLOR = (200, 40, 40)
SCHEDULE_COLOR = (120, 120, 120)


def tether_name(i: int) -> str:
    """``"tether 1"``, ``"tether 2"``, ... (1-based, as a person counts)."""
    return f"tether {i + 1}"


def tether_color(i: int) -> tuple[int, int, int]:
    return TETHER_COLORS[i % len(TETHER_COLORS)]


class Predictor(Protocol):
    """Anything with Stable-Baselines3's ``predict`` (an SB3 model, an ``agents`` policy)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]: ...


def _end_reason(status: str, reason: str) -> str:
    """The summary's reason: the env's termination reason, else how the recording stopped."""
    return reason if status == "terminated" else status


def _km_label(km: float) -> str:
    """A scale bar's label: ``"1,000 km"``, ``"500 m"``."""
    return f"{km:,.0f} km" if km >= 1.0 else f"{km * 1000.0:,.0f} m"


def task_panels(cfg) -> dict[str, bool]:
    """Which of the optional panels apply to the scenario ``cfg``: ``spin`` (a spinning
    formation or a task that asks for spin), ``spacing`` (more than one tether), ``halo``
    (always; titled as a distance from the equilibrium when the reference is the L2 point)."""
    spinning = (cfg.task.target_spin_nmean > 0.0 or cfg.formation.spin_nmean != 0.0
                or max(abs(x) for x in cfg.randomization.spin_range_nmean or (0.0,)) > 0.0)
    return {"spin": bool(spinning), "spacing": cfg.n_tethers > 1, "halo": True}


def halo_title(cfg) -> str:
    """The reference-distance panel's title: a halo, or the L2 point's equilibrium."""
    if cfg.orbit.reference == "l2_point":
        return "distance from the equilibrium x_e [km]"
    return "distance from the halo [km]"


#: the tension plot's top is this many times the episode's 90th percentile of the tensions
#: (when the largest is above that): a reel-in spike of 100 times the typical tension would
#: flatten the rest, and a slack tether (tension 0) must stay visible
TENSION_VIEW_FACTOR = 3.0


def tension_view_range(tension_nn: np.ndarray) -> tuple[float, float] | None:
    """The tension plot's y range [nN] (None: the data's own): from a little below zero (or
    the lowest tension) to :data:`TENSION_VIEW_FACTOR` x the 90th percentile, when spikes
    reach above that."""
    values = np.asarray(tension_nn, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return None
    top = TENSION_VIEW_FACTOR * float(np.percentile(values, 90))
    if top <= 0.0 or float(values.max()) <= top:
        return None
    return (min(float(values.min()), 0.0) - 0.05 * top, top)


#: the share of a plot's width and height a legend covers, for :func:`free_corner`
LEGEND_BOX = (0.4, 0.4)
CORNERS = ("RightTop", "LeftTop", "RightBottom", "LeftBottom")


def free_corner(values, y_range: tuple[float, float] | None = None) -> str:
    """The corner of a plot whose legend-sized box (:data:`LEGEND_BOX` of the width and the
    height) holds the fewest of its points: ``values`` (T, k), one column per line over the
    episode's steps, the y range the plot shows (default the data's); ties go in
    :data:`CORNERS` order.  The viewer draws a legend inside the plot, so it goes where the
    data is not."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    finite = np.isfinite(v)
    if not finite.any():
        return CORNERS[0]
    lo, hi = y_range if y_range is not None else (float(v[finite].min()), float(v[finite].max()))
    span = hi - lo if hi > lo else 1.0
    x = np.broadcast_to(np.linspace(0.0, 1.0, len(v))[:, None], v.shape)[finite]
    y = ((v - lo) / span)[finite]
    w, h = LEGEND_BOX
    boxes = {"RightTop": (x >= 1 - w) & (y >= 1 - h), "LeftTop": (x <= w) & (y >= 1 - h),
             "RightBottom": (x >= 1 - w) & (y <= h), "LeftBottom": (x <= w) & (y <= h)}
    counts = {c: int(np.count_nonzero(boxes[c])) for c in CORNERS}
    return min(CORNERS, key=lambda c: (counts[c], CORNERS.index(c)))


def limit_notes(cfg) -> dict[str, str]:
    """The success criterion's limit of each plotted quantity (its info key), as a panel
    title names it."""
    ok = cfg.success
    notes = {"phi_deviation_deg": f"success: ≤ {ok.max_phi_deviation_deg:g}° from the plane",
             "halo_deviation_km": f"success: ≤ {ok.halo_tolerance_km:,.0f} km"}
    if cfg.n_tethers > 1:
        notes["spacing_error_deg"] = f"success: ≤ {ok.max_spacing_error_deg:g}°"
    if cfg.task.target_spin_nmean > 0.0:
        notes["tether_spin_nmean"] = f"success: mean ≥ {ok.min_final_spin_nmean:g} n at the end"
    return notes


def _day(t: float) -> str:
    return f"day {t:,.1f}" if abs(t - round(t)) > 1e-9 else f"day {t:,.0f}"


def episode_story(cfg, infos: list[dict], status: str
                  ) -> tuple[list[tuple[int, str, str]], list[tuple[int, str, str]]]:
    """The events of a recorded episode, ``(story, end)``, each ``[(step, level, text)]`` in
    step order, ``level`` one of ``"INFO"``, ``"WARN"``, ``"ERROR"``.  The story: the start;
    each intermediate waypoint of the schedule reached or missed at the first control step at
    or after it (the env's rule: every length within max(``length_tolerance_m``,
    ``length_tolerance_fraction`` x target)), or not reached before the episode ended; each
    tether's first slack step; each spell of the tension governor (its first and its last
    step).  The end, on the last step: how the episode ended
    (``infos[-1]["termination_reason"]``) and, for an episode that ended, the verdict:
    success, or each failed criterion of ``infos[-1]["success_failures"]``, one line each."""
    events: list[tuple[int, str, str]] = []
    n = cfg.n_tethers
    t = np.array([float(i["time_days"]) for i in infos])
    lengths = np.array([np.asarray(i["tether_length_m"], dtype=float) for i in infos])
    steps = len(infos) - 1
    first = cfg.task.length_schedule[0][1]
    events.append((0, "INFO", f"start: {cfg.description or cfg.name}; "
                              f"{n} tether(s) at {', '.join(f'{x:,.0f}' for x in first)} m"))
    tol_m = cfg.success.length_tolerance_m
    frac = cfg.success.length_tolerance_fraction
    schedule = cfg.task.length_schedule
    for k, (tk, target) in enumerate(schedule[1:-1], start=1):
        at = np.nonzero(t >= float(tk) - 1e-9)[0]
        target = np.asarray(target, dtype=float)
        tol = np.maximum(tol_m, frac * target)
        what = (f"waypoint {k} ({_day(float(tk))}: "
                f"{', '.join(f'{x:,.0f}' for x in target)} m within {tol.max():,.0f} m)")
        if not at.size:
            if status in ("terminated", "truncated"):
                events.append((steps, "WARN", f"{what} missed: the episode ended first"))
            continue
        j = int(at[0])
        err = np.abs(lengths[j] - target)
        got = ", ".join(f"{x:,.0f}" for x in lengths[j])
        if np.all(err <= tol):
            events.append((j, "INFO", f"{what} reached at {_day(t[j])}: {got} m"))
        else:
            events.append((j, "WARN", f"{what} missed at {_day(t[j])}: {got} m, "
                                      f"{err.max():,.1f} m off"))
    slack = cfg.termination.slack_tension_newton
    tension = np.array([np.asarray(i["tension_newton"], dtype=float) for i in infos])
    for i in range(n):
        low = np.nonzero(tension[1:, i] <= slack)[0]
        if low.size:
            j = int(low[0]) + 1
            events.append((j, "ERROR", f"{tether_name(i)} slack at {_day(t[j])} "
                                       f"(tension {tension[j, i]:.3g} N)"))
    governed = np.array([float(i.get("governor_engaged", 0.0)) > 0.0 for i in infos])
    governed[0] = False  # the reset state: no reel has flown yet
    edges = np.diff(np.r_[False, governed, False].astype(np.int8))
    for first, stop in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        last_step = int(stop) - 1
        if last_step == first:
            events.append((int(first), "INFO", f"tension governor engaged at {_day(t[first])} "
                                               "(1 step)"))
        else:
            events.append((int(first), "INFO", f"tension governor engaged at {_day(t[first])}"))
            if last_step < steps:  # a spell that lasts to the end is never released
                events.append((last_step, "INFO", f"tension governor released at "
                                                  f"{_day(t[last_step])} "
                                                  f"({last_step - first + 1} steps engaged)"))
    events.sort(key=lambda e: e[0])
    last = infos[-1]
    when = f"{_day(t[-1])} (step {steps})"
    if status == "terminated":
        end = [(steps, "ERROR", f"ended early: {last['termination_reason']} at {when}")]
    elif status == "truncated":
        end = [(steps, "INFO", f"reached the horizon at {when}")]
    else:
        end = [(steps, "INFO", f"recording stopped ({status}) at {when}, before the episode "
                               f"ended")]
    if status in ("terminated", "truncated"):
        if bool(last.get("is_success", False)):
            end.append((steps, "INFO", "success: every criterion of the task met"))
        else:
            failures = [f.strip() for f in str(last.get("success_failures", "")).split(",")
                        if f.strip()]
            end += [(steps, "WARN", f"failed: {f}") for f in failures or ["(no criterion named)"]]
    return events, end


def day_index(time_days) -> np.ndarray | None:
    """The ``day`` timeline of samples at ``time_days``: their whole mission days (int64), or
    None when a sample falls between days (a control interval that is not a whole number of
    days), where only ``step`` and ``mission_time`` are written."""
    t = np.asarray(time_days, dtype=float)
    day = np.round(t)
    if t.size == 0 or np.max(np.abs(t - day)) > 1e-6:
        return None
    return day.astype(np.int64)


def blueprint(n_tethers: int = 2, orbit_extent: float = 1.0, formation_radius: float = 1.0,
              *, panels: dict[str, bool] | None = None, halo: str = "distance from the halo [km]",
              steps: int = 0, orbit_unit_km: float = ORBIT_UNIT_KM,
              limits: dict[str, str] | None = None,
              tension_range: tuple[float, float] | None = None,
              corners: dict[str, str] | None = None, timeline: str = "step"):
    """The layout sent with every recording, for a 1600 x 1000 screen: the orbit and the
    formation (3D, with scale bars) on the left, a grid of time series on the right (one
    quantity per plot, over the whole episode; only the ``panels`` of :func:`task_panels`
    that apply, the reference distance titled ``halo``), the time panel on ``timeline``
    (``day`` or ``step``) at ``steps``/:data:`PLAY_SECONDS` frames a second, so that Play runs
    the episode in about 20 s.  The 3D cameras look at L2 and at the parent from above the x-z
    plane, at
    ``orbit_extent`` [``orbit_unit_km``] and ``formation_radius`` (the orbit's and the
    formation's sizes; the formation's entities are scaled to a unit radius).  ``limits``
    adds the success criterion's limit of a quantity (its info key) to its panel's title;
    ``tension_range`` [nN] fixes the tension plot's y range (:func:`tension_view_range`);
    ``corners`` puts each plot's legend (by its quantity's info key, ``"shaping"`` and
    ``"return"`` for the reward's) in a corner away from the data (:func:`free_corner`)."""
    import rerun.blueprint as rrb

    panels = {"spin": True, "spacing": n_tethers > 1, "halo": True} if panels is None \
        else panels
    limits = limits or {}
    corners = corners or {}

    whole_episode = rrb.TimeAxis(view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()))

    def plot(title: str, *paths: str, corner="RightBottom", y_range=None):
        axis_y = None if y_range is None else rrb.ScalarAxis(range=y_range)
        return rrb.TimeSeriesView(name=title, origin="/series",
                                  contents=[f"+ {p}/**" for p in paths], axis_x=whole_episode,
                                  axis_y=axis_y, plot_legend=rrb.PlotLegend(corner=corner))

    t = {key: f"/series/{name}" for key, (name, _, _) in TETHER_SERIES.items()}
    titles = {key: title + (f"; {limits[key]}" if key in limits else "")
              for key, (_, _, title) in TETHER_SERIES.items()}
    if "halo_deviation_km" in limits:
        halo = f"{halo}; {limits['halo_deviation_km']}"
    g = {key: (title, f"/series/{name}") for key, (name, _, title, _) in SCALAR_SERIES.items()}
    c = {"tether_length_m": "RightTop", "tether_rate_m_s": "RightBottom",
         "tension_newton": "RightTop", "tether_spin_nmean": "LeftTop",
         "phi_deviation_deg": "RightBottom", "spacing_error_deg": "RightBottom",
         "halo_deviation_km": "LeftTop", "thrust_newton": "RightBottom",
         "delta_v_m_s": "LeftTop", "shaping": "LeftBottom", "return": "LeftTop", **corners}
    plots = [
        plot(titles["tether_length_m"], t["tether_length_m"], corner=c["tether_length_m"]),
        plot(titles["tether_rate_m_s"], t["tether_rate_m_s"], corner=c["tether_rate_m_s"]),
        plot(titles["tension_newton"] if tension_range is None
             else f"{titles['tension_newton']}; spikes above {tension_range[1]:,.3g} clipped",
             t["tension_newton"], corner=c["tension_newton"], y_range=tension_range),
    ]
    if panels.get("spin", True):
        plots.append(plot(titles["tether_spin_nmean"], t["tether_spin_nmean"],
                          corner=c["tether_spin_nmean"]))
    plots.append(plot(titles["phi_deviation_deg"], t["phi_deviation_deg"],
                      corner=c["phi_deviation_deg"]))
    if panels.get("spacing", n_tethers > 1):
        plots.append(plot(titles["spacing_error_deg"], t["spacing_error_deg"],
                          corner=c["spacing_error_deg"]))
    if panels.get("halo", True):
        plots.append(plot(halo, g["halo_deviation_km"][1], corner=c["halo_deviation_km"]))
    plots += [
        plot(*g["thrust_newton"], corner=c["thrust_newton"]),
        plot(*g["delta_v_m_s"], corner=c["delta_v_m_s"]),
        plot("reward: shaping terms per step", "/series/reward/shaping", corner=c["shaping"]),
        plot("return so far; alive, success, end", "/series/return",
             "/series/reward/events", corner=c["return"]),
    ]
    series = rrb.Grid(*plots, grid_columns=3)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(
                name=f"orbit [{_km_label(orbit_unit_km)}], rotating frame about L2 "
                     "(x away from the Sun)",
                origin="/orbit", background=[250, 250, 250],
                eye_controls=rrb.EyeControls3D(
                    position=[-2.2 * orbit_extent, -1.1 * orbit_extent, 0.9 * orbit_extent],
                    look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, 1.0])),
                rrb.Spatial3DView(
                    name="formation [m], parent at the origin, same axes",
                    origin="/formation", background=[250, 250, 250],
                    eye_controls=rrb.EyeControls3D(
                        position=[0.5 * formation_radius, -2.2 * formation_radius,
                                  1.6 * formation_radius],
                        look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, 1.0])),
                         rrb.TextLogView(name="events", origin="/events"),
                         row_shares=[4.5, 4.5, 2.5]),
            series, column_shares=[2, 3]),
        rrb.TimePanel(timeline=timeline, fps=max(1.0, steps / PLAY_SECONDS),
                      state="collapsed"),
        rrb.BlueprintPanel(state="hidden"), rrb.SelectionPanel(state="hidden"))


def _nice_bar(x: float) -> float:
    return nice_length(x) or 1.0


def _scale_bar(rec, path: str, origin, length: float, label: str) -> None:
    """A labelled bar of ``length`` along x from ``origin``, with end ticks."""
    import rerun as rr

    o = np.asarray(origin, dtype=float)
    tick = 0.08 * length
    strips = [[o, o + [length, 0.0, 0.0]],
              [o + [0.0, -tick, 0.0], o + [0.0, tick, 0.0]],
              [o + [length, -tick, 0.0], o + [length, tick, 0.0]]]
    rec.log(path, rr.LineStrips3D(strips, colors=[PARENT_COLOR] * 3,
                                  radii=rr.Radius.ui_points(1.5)), static=True)
    rec.log(f"{path}/label", rr.Points3D([o + [0.5 * length, 2.5 * tick, 0.0]],
                                         labels=[label], radii=rr.Radius.ui_points(0.1),
                                         colors=[PARENT_COLOR]), static=True)


class EpisodeRecorder:
    """Buffers one episode of a :class:`~tether_gym.envs.formation_env.FormationEnv` and writes
    it as a rerun recording.

    Call :meth:`begin` after ``reset``, :meth:`add` after each ``step`` and :meth:`write` once.
    Only references to the ``info`` dicts (fresh per step) and copies of the state are kept.
    """

    def __init__(self, env: gym.Env):
        self.base = env.unwrapped
        self.infos: list[dict] = []
        self.states: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.status = "closed"

    def begin(self, info: dict) -> None:
        self.infos = [info]
        self.states = [self.base.state]
        self.rewards = []

    def add(self, reward: float, terminated: bool, truncated: bool, info: dict) -> None:
        self.infos.append(info)
        self.states.append(self.base.state)
        self.rewards.append(float(reward))
        if terminated:
            self.status = "terminated"
        elif truncated:
            self.status = "truncated"

    @property
    def steps(self) -> int:
        return len(self.rewards)

    def write(self, path: str | os.PathLike, status: str | None = None) -> dict[str, Any]:
        """Write the buffered episode to ``path`` atomically; returns ``{"steps", "return",
        "termination_reason", "path"}``.  ``status`` (``"terminated"``, ``"truncated"``,
        ``"max_steps"``, ``"reset"``, ``"closed"``) defaults to how the episode ended."""
        import rerun as rr  # the recording dependency stays out of the env import path

        status = status or self.status
        infos, steps = self.infos, self.steps
        n = self.base.config.n_tethers
        time_days = np.array([i["time_days"] for i in infos], dtype=float)
        reason = _end_reason(status, infos[-1]["termination_reason"])
        step_index = np.arange(steps + 1)
        seconds = np.round(time_days * _SECONDS_PER_DAY, 6)  # whole microseconds
        index_all = [rr.TimeColumn("step", sequence=step_index),
                     rr.TimeColumn("mission_time", duration=seconds)]
        index_steps = [rr.TimeColumn("step", sequence=step_index[1:]),
                       rr.TimeColumn("mission_time", duration=seconds[1:])]
        day = day_index(time_days)
        if day is not None:  # whole-day steps: a day timeline, the one the viewer opens on
            index_all.insert(0, rr.TimeColumn("day", sequence=day))
            index_steps.insert(0, rr.TimeColumn("day", sequence=day[1:]))

        y = np.stack(self.states)                                     # (T+1, 6 + 6N)
        parent_km = y[:, :3] * (units.LENGTH_UNIT_M / 1000.0)
        u = y[:, 6:6 + 6 * n].reshape(-1, n, 6)[:, :, :3]             # (T+1, N, 3)
        lengths = np.stack([i["tether_length_m"] for i in infos])     # (T+1, N)
        subsats = u * lengths[:, :, None]
        track_km = self.base.reference_halo.track_km()
        colors = [tether_color(i) for i in range(n)]
        names = [tether_name(i) for i in range(n)]

        def scalars(path: str, values, index, name: str, color) -> None:
            rec.log(path, rr.SeriesLines(names=[name], colors=[color], widths=[1.5]),
                    static=True)
            rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(
                scalars=np.asarray(values, dtype=float)))

        cfg = self.base.config
        # the camera frames the reference and the parent's path together (at the L2 point the
        # reference is a point and the parent stays within metres of it), at least 1 km
        extent_km = max(float(np.max(np.abs(track_km))) if track_km.size else 0.0,
                        float(np.max(np.abs(parent_km))), ORBIT_FLOOR_KM)
        unit_km = ORBIT_UNIT_KM if extent_km >= ORBIT_SMALL_KM else 1.0
        track = track_km / unit_km
        parent = parent_km / unit_km
        extent = extent_km / unit_km
        story, end = episode_story(cfg, infos, status)
        tension_range = tension_view_range(
            1e9 * np.stack([np.asarray(i["tension_newton"], dtype=float) for i in infos]))
        corners = {}
        for key, (_, factor, _) in TETHER_SERIES.items():
            values = np.stack([np.asarray(i[key], dtype=float) for i in infos]) * factor
            if key == "tether_length_m":
                values = np.column_stack([values, [np.asarray(i["scheduled_length_m"])[0]
                                                   for i in infos]])
            corners[key] = free_corner(values, tension_range if key == "tension_newton"
                                       else None)
        for key, (_, factor, _, _) in SCALAR_SERIES.items():
            corners[key] = free_corner(np.array([float(i[key]) for i in infos]) * factor)
        if steps:
            corners["shaping"] = free_corner(np.array(
                [[i[k] for k in core.REWARD_KEYS if k.removeprefix("reward_")
                  not in REWARD_EVENTS] for i in infos[1:]]))
            corners["return"] = free_corner(np.cumsum(self.rewards))
        levels = {"INFO": rr.TextLogLevel.INFO, "WARN": rr.TextLogLevel.WARN,
                  "ERROR": rr.TextLogLevel.ERROR}
        target = Path(path)
        with atomic_path(target) as tmp:
            rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
            rec.save(tmp, default_blueprint=blueprint(
                n, extent, 1.0, panels=task_panels(cfg), halo=halo_title(cfg), steps=steps,
                orbit_unit_km=unit_km, limits=limit_notes(cfg), tension_range=tension_range,
                corners=corners, timeline="step" if day is None else "day"))
            # --- time series: /series/<quantity_unit>/tether_<k>, in display units
            for key, (name, factor, _) in TETHER_SERIES.items():
                values = np.stack([i[key] for i in infos]).astype(float, copy=False) * factor
                for k in range(n):
                    scalars(f"/series/{name}/tether_{k + 1}", values[:, k], index_all,
                            names[k], colors[k])
            scalars("/series/tether_spin_nmean/mean", [i["spin_nmean"] for i in infos],
                    index_all, "mean", MEAN_COLOR)
            # the schedule beside the lengths (goal-conditioned tasks: the goal, read from the
            # info, and its spin band), and the success limits as lines
            sched = np.stack([np.asarray(i["scheduled_length_m"], dtype=float) for i in infos])
            if "goal_lengths_m" in infos[0]:
                goal = np.stack([np.asarray(i["goal_lengths_m"], dtype=float) for i in infos])
                for k in range(n):
                    scalars(f"/series/tether_length_m/goal_{k + 1}", goal[:, k], index_all,
                            f"goal, {names[k]}", colors[k])
                spin = np.array([float(i["goal_spin_nmean"]) for i in infos])
                band = 1.0 + cfg.goal.goal_spin_tolerance
                scalars("/series/tether_spin_nmean/goal", spin, index_all, "goal", MEAN_COLOR)
                for leaf, om in (("goal_band_upper", (spin + 1.0) * band),
                                 ("goal_band_lower", (spin + 1.0) / band)):
                    scalars(f"/series/tether_spin_nmean/{leaf}", om - 1.0, index_all,
                            f"goal ±{100 * cfg.goal.goal_spin_tolerance:g} %", LIMIT_COLOR)
            elif np.allclose(sched, sched[:, :1]):
                scalars("/series/tether_length_m/schedule", sched[:, 0], index_all,
                        "schedule", SCHEDULE_COLOR)
            else:
                for k in range(n):
                    scalars(f"/series/tether_length_m/schedule_{k + 1}", sched[:, k],
                            index_all, f"schedule, {names[k]}", SCHEDULE_COLOR)
            ok = cfg.success
            limits = [("phi_deviation_deg", "success_limit_upper", ok.max_phi_deviation_deg,
                       "success limit"),
                      ("phi_deviation_deg", "success_limit_lower", -ok.max_phi_deviation_deg,
                       "success limit"),
                      ("halo_deviation_km", "success_limit", ok.halo_tolerance_km,
                       "success limit")]
            if n > 1:
                limits.append(("spacing_error_deg", "success_limit_upper",
                               ok.max_spacing_error_deg, "success limit"))
                limits.append(("spacing_error_deg", "success_limit_lower",
                               -ok.max_spacing_error_deg, "success limit"))
            if cfg.task.target_spin_nmean > 0.0:
                limits.append(("tether_spin_nmean", "success_limit_at_end",
                               ok.min_final_spin_nmean, "success: mean spin at the end"))
            for name, leaf, value, label in limits:
                data = np.abs(np.stack([np.asarray(i[name], dtype=float).ravel()
                                        for i in infos]))
                if np.max(data) >= LIMIT_SHOWN_FROM * abs(value):
                    # a limit far above the data would flatten it: then it is in the title
                    scalars(f"/series/{name}/{leaf}", np.full(steps + 1, float(value)),
                            index_all, label, LIMIT_COLOR)
            # the tension governor's interventions and the constraint cost, per step
            if steps:
                scalars("/series/governor_engaged",
                        [float(i.get("governor_engaged", 0.0)) for i in infos[1:]],
                        index_steps, "governor engaged", MEAN_COLOR)
                scalars("/series/cost", [float(i.get("cost", 0.0)) for i in infos[1:]],
                        index_steps, "cost", LIMIT_COLOR)
            for key, (name, factor, _, label) in SCALAR_SERIES.items():
                scalars(f"/series/{name}", np.array([i[key] for i in infos], float) * factor,
                        index_all, label, MEAN_COLOR)
            if steps:
                palette = TETHER_COLORS[::-1]
                shaping = [k for k in core.REWARD_KEYS
                           if k.removeprefix("reward_") not in REWARD_EVENTS]
                for j, key in enumerate(shaping):
                    term = key.removeprefix("reward_")
                    scalars(f"/series/reward/shaping/{term}",
                            [i[key] for i in infos[1:]], index_steps, term,
                            palette[j % len(palette)])
                for j, term in enumerate(REWARD_EVENTS):
                    scalars(f"/series/reward/events/{term}",
                            [i[f"reward_{term}"] for i in infos[1:]], index_steps, term,
                            ((44, 160, 44), (214, 39, 40), (31, 119, 180))[j])
                scalars("/series/return", np.cumsum(self.rewards), index_steps,
                        "return so far", PARENT_COLOR)
            # --- orbit view [1000 km]
            rec.log("/orbit/reference", rr.LineStrips3D([track], colors=[[150, 170, 210]],
                                                        radii=rr.Radius.ui_points(1.0)),
                    static=True)
            at_point = cfg.orbit.reference == "l2_point"
            if not at_point:  # at the L2 point the reference is L2's own label's place
                top = int(np.argmax(track[:, 2])) if len(track) > 1 else 0
                rec.log("/orbit/reference/label", rr.Points3D(
                    [track[top]], labels=["reference halo"], colors=[[110, 130, 180]],
                    radii=rr.Radius.ui_points(2.0)), static=True)
            # the trail grows with the cursor: row k holds the path up to step k
            rec.send_columns("/orbit/parent_trail", indexes=index_all,
                             columns=rr.LineStrips3D.columns(
                                 strips=[parent[:k + 1] for k in range(steps + 1)]))
            rec.log("/orbit/parent_trail", rr.LineStrips3D.from_fields(
                colors=[[230, 120, 20]], radii=rr.Radius.ui_points(1.5)), static=True)
            rec.log("/orbit/parent", rr.Points3D.from_fields(
                colors=[[200, 40, 40]], radii=rr.Radius.ui_points(6.0), labels=["parent"],
                show_labels=True), static=True)
            rec.send_columns("/orbit/parent", indexes=index_all,
                             columns=rr.Points3D.columns(positions=parent))
            rec.log("/orbit/L2", rr.Points3D([[0.0, 0.0, 0.0]],
                                             labels=["L2, the reference" if at_point else "L2"],
                                             colors=[[30, 30, 30]],
                                             radii=rr.Radius.ui_points(4.0)), static=True)
            arrow = 0.5 * extent
            rec.log("/orbit/earth_direction",
                    rr.Arrows3D(vectors=[[-arrow, 0.0, 0.0]], colors=[[40, 150, 80]],
                                labels=[f"to the Earth ({EARTH_DISTANCE_KM:,.0f} km)"],
                                radii=rr.Radius.ui_points(1.5)), static=True)
            bar = _nice_bar(0.4 * extent_km) / unit_km
            _scale_bar(rec, "/orbit/scale", [-extent, -1.15 * extent, 0.0], bar,
                       _km_label(bar * unit_km))
            # --- formation view [m], parent frame (S_L axes, origin at the parent)
            rec.log("/formation/parent", rr.Points3D([[0.0, 0.0, 0.0]], labels=["parent"],
                                                     colors=[PARENT_COLOR],
                                                     radii=rr.Radius.ui_points(6.0)),
                    static=True)
            partition = np.full(steps + 1, n)
            rec.log("/formation/subsatellites", rr.Points3D.from_fields(
                radii=rr.Radius.ui_points(6.0), colors=colors,
                labels=[f"sub {k + 1}" for k in range(n)], show_labels=True), static=True)
            rec.send_columns("/formation/subsatellites", indexes=index_all,
                             columns=rr.Points3D.columns(
                                 positions=subsats.reshape(-1, 3)).partition(partition))
            rec.log("/formation/tethers", rr.LineStrips3D.from_fields(
                colors=colors, radii=rr.Radius.ui_points(2.0)), static=True)
            segments = np.stack([np.zeros_like(subsats), subsats], axis=2)  # (T+1, N, 2, 3)
            rec.send_columns("/formation/tethers", indexes=index_all,
                             columns=rr.LineStrips3D.columns(
                                 strips=segments.reshape(-1, 2, 3)).partition(partition))
            # the view follows the formation's current size: each entity's transform scales
            # metres by 1 / (the longest length now), so the formation keeps its size on the
            # screen while the circle, the scale bar and the axes, in metres, follow it
            current = np.maximum(lengths.max(axis=1), 1e-9)                # (T+1,)
            zoom = np.repeat((1.0 / current)[:, None], 3, axis=1)
            angle = np.linspace(0.0, 2 * np.pi, 97)
            ring = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
            rec.log("/formation/spin_plane", rr.LineStrips3D.from_fields(
                colors=[[150, 150, 150]], radii=rr.Radius.ui_points(1.0)), static=True)
            rec.send_columns("/formation/spin_plane", indexes=index_all,
                             columns=rr.LineStrips3D.columns(
                                 strips=[r * ring for r in current]))
            rec.log("/formation/spin_plane/label", rr.Points3D.from_fields(
                colors=[[120, 120, 120]], radii=rr.Radius.ui_points(2.0), show_labels=True),
                static=True)
            rec.send_columns("/formation/spin_plane/label", indexes=index_all,
                             columns=rr.Points3D.columns(
                                 positions=[[r * np.cos(-0.5), r * np.sin(-0.5), 0.0]
                                            for r in current],
                                 labels=[f"x-y plane, r = {r:,.0f} m (longest length now)"
                                         for r in current]))
            bars = np.array([_nice_bar(0.5 * r) for r in current])
            strips, label_at, label_text = [], [], []
            for r, bar in zip(current, bars, strict=True):
                o = np.array([-r, -1.2 * r, 0.0])
                tick = 0.08 * bar
                strips += [[o, o + [bar, 0.0, 0.0]],
                           [o + [0.0, -tick, 0.0], o + [0.0, tick, 0.0]],
                           [o + [bar, -tick, 0.0], o + [bar, tick, 0.0]]]
                label_at.append(o + [0.5 * bar, 2.5 * tick, 0.0])
                label_text.append(f"{bar:,.0f} m" if bar >= 1.0 else f"{bar:g} m")
            rec.log("/formation/scale", rr.LineStrips3D.from_fields(
                colors=[PARENT_COLOR], radii=rr.Radius.ui_points(1.5)), static=True)
            rec.send_columns("/formation/scale", indexes=index_all,
                             columns=rr.LineStrips3D.columns(strips=strips).partition(
                                 np.full(steps + 1, 3)))
            rec.log("/formation/scale/label", rr.Points3D.from_fields(
                colors=[PARENT_COLOR], radii=rr.Radius.ui_points(0.1), show_labels=True),
                static=True)
            rec.send_columns("/formation/scale/label", indexes=index_all,
                             columns=rr.Points3D.columns(positions=label_at, labels=label_text))
            # the axes show directions only: drawn in the view's units (the longest length
            # now is 1), unscaled
            rec.log("/formation/axes", rr.Arrows3D(
                vectors=0.45 * np.eye(3), labels=["+x", "+y", "+z"],
                colors=[[120, 120, 120]] * 3, radii=rr.Radius.ui_points(1.0)), static=True)
            for entity in ("/formation/subsatellites", "/formation/tethers",
                           "/formation/spin_plane", "/formation/scale"):
                rec.send_columns(entity, indexes=index_all,
                                 columns=rr.Transform3D.columns(scale=zoom))
            # --- events: the story (start, waypoints, slack, governor) and the end
            for entity, part in (("/events/story", story), ("/events/termination", end)):
                if not part:
                    continue
                at = np.array([e[0] for e in part])
                rec.send_columns(entity,
                                 indexes=([] if day is None else
                                          [rr.TimeColumn("day", sequence=day[at])])
                                 + [rr.TimeColumn("step", sequence=at),
                                    rr.TimeColumn("mission_time", duration=seconds[at])],
                                 columns=rr.TextLog.columns(text=[e[2] for e in part],
                                                            level=[levels[e[1]] for e in part]))
            rec.flush()
            rec.disconnect()
        return {"steps": steps, "return": float(np.sum(self.rewards)),
                "termination_reason": reason, "path": str(target)}


class RecordEpisodes(gym.Wrapper):
    """Record episodes of a ``FormationEnv`` as rerun files, like gymnasium's ``RecordVideo``.

    Episode ``k`` (0 for the first ``reset``) is recorded if ``episode_trigger(k)`` is true
    (``None``: every episode) to ``<folder>/<name_prefix>-episode-<k>.rrd``, written when it
    terminates or truncates; an episode cut short by ``reset`` or ``close`` is written then, with
    the reason ``"reset"`` / ``"closed"``.  ``recorded`` lists the summaries of the files
    written (see :meth:`EpisodeRecorder.write`).

    >>> env = RecordEpisodes(gym.make("TetherGym/HaloDeployment-v1"), "videos",
    ...                      episode_trigger=lambda k: k % 100 == 0)   # doctest: +SKIP
    """

    def __init__(self, env: gym.Env, folder: str | os.PathLike,
                 episode_trigger: Callable[[int], bool] | None = None,
                 name_prefix: str = "episode"):
        super().__init__(env)
        if not hasattr(env.unwrapped, "_batch"):
            raise TypeError(f"RecordEpisodes needs a tether_gym FormationEnv, got {env.unwrapped}")
        import rerun  # noqa: F401  (fail early, not at the first episode's end)

        self.folder = Path(folder)
        self.episode_trigger = episode_trigger
        self.name_prefix = name_prefix
        self.episode_id = -1
        self.recorded: list[dict[str, Any]] = []
        self._recorder: EpisodeRecorder | None = None

    def path_for(self, episode_id: int) -> Path:
        return self.folder / f"{self.name_prefix}-episode-{episode_id}.rrd"

    def _write(self, status: str | None = None) -> None:
        recorder, self._recorder = self._recorder, None
        if recorder is not None:
            self.recorded.append(recorder.write(self.path_for(self.episode_id), status))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self._recorder is not None:
            self._write("reset")
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode_id += 1
        if self.episode_trigger is None or self.episode_trigger(self.episode_id):
            self._recorder = EpisodeRecorder(self.env)
            self._recorder.begin(info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._recorder is not None:
            self._recorder.add(reward, terminated, truncated, info)
            if terminated or truncated:
                self._write()
        return obs, reward, terminated, truncated, info

    def close(self):
        try:
            if self._recorder is not None:
                self._write("closed")
        finally:
            super().close()


def record_episode(policy: Predictor, scenario: str, path: str | os.PathLike, seed: int = 0,
                   max_steps: int | None = None, **overrides: Any) -> dict[str, Any]:
    """Run one episode of ``policy`` and write it as a rerun recording to ``path``.

    Args:
        policy: an object with SB3's ``predict(obs, deterministic=True) -> (action, state)``,
            called on the scalar env's observation.
        scenario: a registered id, a short name (``"HaloDeployment"``) or a scenario name
            (``"halo_deployment"``).
        path: the ``.rrd`` file to write (its directory is created).
        seed: seed of ``env.reset``.
        max_steps: stop after this many steps at most (``None``: until the episode ends).
        **overrides: scenario settings for ``gymnasium.make`` (``horizon_days=5.0``).

    Returns:
        ``{"steps", "return", "termination_reason", "path"}``; the reason is the env's
        ``info["termination_reason"]`` if the episode terminated, ``"truncated"`` at the
        horizon, ``"max_steps"`` if ``max_steps`` stopped it.
    """
    import rerun  # noqa: F401

    env = gym.make(resolve_env_id(scenario), **overrides)
    try:
        recorder = EpisodeRecorder(env)
        obs, info = env.reset(seed=seed)
        recorder.begin(info)
        terminated = truncated = False
        while not (terminated or truncated) and (max_steps is None
                                                 or recorder.steps < max_steps):
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            recorder.add(reward, terminated, truncated, info)
        status = None if (terminated or truncated) else "max_steps"
        return recorder.write(path, status)
    finally:
        env.close()
