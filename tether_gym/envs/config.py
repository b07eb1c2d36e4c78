"""Scenario configuration: the typed, validated description of one environment.

A scenario is ten sections of SI-unit settings, each a frozen pydantic model
(``extra="forbid"``) whose fields carry their type, unit, allowed range and meaning in the
field metadata.  YAML files in ``configs/scenarios/`` set any subset of them; missing keys keep
the defaults below.  Keyword overrides (``gymnasium.make(id, horizon_days=30,
spin_weight=2.0)``) name a leaf key directly (every leaf name is unique across sections) or pass
a whole section as a dict (``reward={"spin_weight": 2.0}``).

Everything is validated when the configuration is built: an unknown key, a wrong type or a
value out of range raises :class:`ConfigError` naming the key, the value and the allowed range
(pydantic's errors are translated, so the message is the same whether the value came from a
YAML file, a keyword or ``reset(options=...)``).  The cross-field rules (per-tether lists
broadcast to N, lengths inside the reel limits, the mass ratios, the steps per episode) are
validators of :class:`ScenarioConfig`.  :func:`describe` (the settings table of
``docs/environments.md``) and :func:`json_schema` (``configs/scenario.schema.json``) are
generated from the models.

=================  ==========================================================================
section            sets
=================  ==========================================================================
``formation``      N, masses [kg], initial tether lengths [m], angles [deg] and rates [n]
``orbit``          the parent's reference orbit: a Table 1 row, Genesis north/south, any
                   A_z of a family, or the L2 point; the starting phase
``task``           the length schedule (waypoints [days, m]), horizon and control interval
                   [days], the target spin [n]
``actuators``      reel rate [m/s] and acceleration [m/s^2] limits, length limits [m],
                   maximum parent thrust [N]
``reward``         the success bonus, the shaping budgets, the relative weights and scales
                   of the per-step terms (see the env's docstring)
``success``        the mission's success criterion (``info["is_success"]``)
``termination``    slack tension [N], minimum subsatellite separation [m], halo limit [km]
``randomization``  reset-time injection errors [km, m/s], angle and rate perturbations,
                   initial-spin, mass-ratio and SRP-area ranges
``srp``            solar radiation pressure (off by default): areas [m^2], reflectivities,
                   the pressure [N/m^2]
``physics``        equations (``corrected`` or as printed), integrator tolerances
=================  ==========================================================================
"""

from __future__ import annotations

import difflib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from tether_gym.registration import scenario_names
from tether_gym.resources import scenario_dir

#: Directory of the shipped scenario files (package data ``tether_gym.configs``; the repository's
#: ``configs/scenarios``).
SCENARIO_DIR = scenario_dir()

MAX_TETHERS = 8


class ConfigError(ValueError):
    """A scenario setting is unknown, of the wrong type or out of range."""


# ------------------------------------------------------------------------------------------
# Field types: one declaration per setting gives pydantic its type and bounds, and the docs,
# the template, the JSON Schema and the error messages their unit, range and meaning.
# ------------------------------------------------------------------------------------------
class _Spec:
    """A setting's declaration (``_spec``); :class:`_SectionMeta` turns it into a field."""

    def __init__(self, default, meta: dict):
        self.default, self.meta = default, meta


def _spec(default, kind: str, lo=None, hi=None, *, lo_open=False, hi_open=False, choices=None,
          unit: str = "", doc: str = "", per_tether: bool = False, optional: bool = False):
    """A setting with its validation metadata.

    kind: "float", "int", "bool", "str" (one of ``choices``), "floats" (a number or a list of N
    numbers, broadcast to N), "range" (a pair [lo, hi] with lo <= hi, or null when
    ``optional``), "waypoints".  ``lo``/``hi`` bound the numbers (open with ``lo_open`` /
    ``hi_open``); they become pydantic's ``gt``/``ge``/``lt``/``le`` constraints.
    """
    meta = dict(kind=kind, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, choices=choices,
                unit=unit, doc=doc, per_tether=per_tether, optional=optional)
    return _Spec(default, meta)


def _bounds(meta) -> dict:
    out = {}
    if meta["lo"] is not None:
        out["gt" if meta["lo_open"] else "ge"] = meta["lo"]
    if meta["hi"] is not None:
        out["lt" if meta["hi_open"] else "le"] = meta["hi"]
    return out


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _integral(v):
    """An integer written as a float (``2.0e6``) is an integer."""
    return int(v) if isinstance(v, float) and v.is_integer() else v


def _as_tuple(v):
    """A single number is a one-element list (broadcast to N later)."""
    return (v,) if _is_number(v) else v


def _ordered(v):
    if v is not None and v[0] > v[1]:
        raise ValueError("is not a range: expected lo <= hi")
    return v


def _waypoint_lists(v):
    """``[[t, l], ...]`` -> ``[[t, [l]], ...]`` (anything malformed is left for the checks)."""
    if isinstance(v, list | tuple):
        return [[wp[0], _as_tuple(wp[1])] if isinstance(wp, list | tuple) and len(wp) == 2
                else wp for wp in v]
    return v


def _increasing(v):
    times = [t for t, _ in v]
    if times[0] != 0.0:
        raise ValueError(f"must start at t = 0 (times {times}): the schedule starts at the "
                         "start of the episode")
    if any(b <= a for a, b in zip(times[:-1], times[1:], strict=True)):
        raise ValueError(f"times {times} must be strictly increasing")
    return v


def _field_type(meta):
    """The pydantic type of a setting (strict: no string or bool read as a number)."""
    kind = meta["kind"]
    number = Annotated[float, Field(strict=True, allow_inf_nan=False, **_bounds(meta))]
    if kind == "float":
        tp = number
    elif kind == "int":
        tp = Annotated[int, BeforeValidator(_integral), Field(strict=True, **_bounds(meta))]
    elif kind == "bool":
        tp = Annotated[bool, Field(strict=True)]
    elif kind == "str":
        tp = Literal[tuple(meta["choices"])]
    elif kind == "floats":
        tp = Annotated[tuple[number, ...],
                       BeforeValidator(_as_tuple, json_schema_input_type=number | list[number]),
                       Field(min_length=1)]
    elif kind == "range":
        tp = Annotated[tuple[number, number], AfterValidator(_ordered)]
    elif kind == "waypoints":
        time = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1e5)]
        length = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0,
                                        le=meta["hi"])]
        lengths = Annotated[tuple[length, ...], Field(min_length=1)]
        tp = Annotated[tuple[tuple[time, lengths], ...],
                       BeforeValidator(_waypoint_lists,
                                       json_schema_input_type=list[tuple[time,
                                                                         length | lengths]]),
                       Field(min_length=1), AfterValidator(_increasing)]
    else:
        raise AssertionError(kind)
    return Optional[tp] if meta["optional"] else tp  # noqa: UP045 (a runtime type object)


class _SectionMeta(type(BaseModel)):
    """Turns each ``name: type = _spec(...)`` of a section into a pydantic field whose type
    and constraints come from the spec (so the bounds are written once)."""

    def __new__(mcs, name, bases, namespace, **kwargs):
        annotations = dict(namespace.get("__annotations__", {}))
        for key, value in list(namespace.items()):
            if isinstance(value, _Spec):
                m = value.meta
                extra = {k: m[k] for k in ("kind", "unit", "per_tether") if m[k]}
                annotations[key] = _field_type(m)
                namespace[key] = Field(value.default, description=m["doc"],
                                       json_schema_extra={"x-" + k: v for k, v in extra.items()})
                namespace.setdefault("__setting_meta__", {})[key] = m
        namespace["__annotations__"] = annotations
        return super().__new__(mcs, name, bases, namespace, **kwargs)


class _Section(BaseModel, metaclass=_SectionMeta):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    @classmethod
    def settings(cls) -> dict[str, dict]:
        """Every setting of the section with its metadata (kind, range, unit, doc)."""
        return dict(cls.__dict__.get("__setting_meta__", {}))

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        return {k: f.default for k, f in cls.model_fields.items()}


class FormationConfig(_Section):
    """The hub-and-spoke formation at the start of an episode (before randomisation)."""

    parent_mass_kg: float = _spec(100.0, "float", 0.0, 1e6, lo_open=True, unit="kg",
                                  doc="mass of the parent satellite")
    sub_masses_kg: tuple = _spec((100.0, 100.0), "floats", 0.0, 1e6, lo_open=True, unit="kg",
                                 doc="masses of the N subsatellites (N = length of this list, "
                                     f"1..{MAX_TETHERS}); the paper's mu_i = 1/3 is 100/100/100")
    tether_length_m: tuple = _spec(200.0, "floats", 0.0, 1e9, lo_open=True, unit="m",
                                   doc="initial tether lengths (one number for all)",
                                   per_tether=True)
    theta_deg: tuple | None = _spec(None, "floats", -360.0, 360.0, unit="deg", per_tether=True,
                                    optional=True,
                                    doc="initial in-plane angles theta_i (Eq. 1); null spaces "
                                        "them evenly, 360 (i-1)/N")
    phi_deg: tuple = _spec(90.0, "floats", 0.0, 180.0, lo_open=True, hi_open=True,
                           unit="deg", per_tether=True,
                           doc="initial out-of-plane angles phi_i (90 = in the x-y plane); "
                               "the paper starts at 85 and 95 deg (Sec. IV.B)")
    spin_nmean: float = _spec(10.0, "float", -1e4, 1e4, unit="n",
                          doc="initial in-plane rate theta_i' of every tether")
    phi_rate_nmean: tuple = _spec(0.0, "floats", -1e4, 1e4, unit="n", per_tether=True,
                              doc="initial out-of-plane rates phi_i'")


ORBITS = ("table1_200000", "table1_400000", "table1_600000", "genesis_north",
          "genesis_south", "family", "l2_point")


class OrbitConfig(_Section):
    """The parent's reference orbit (its centre of mass starts on it)."""

    reference: str = _spec("genesis_south", "str", choices=ORBITS,
                       doc="a corrected Table 1 row, the Genesis northern/southern halo (Fig. "
                           "8a), any A_z of a family ('family', with az_km and family), or "
                           "the static equilibrium at L2 ('l2_point', Sec. III)")
    family: str = _spec("southern", "str", choices=("northern", "southern"),
                        doc="halo family when reference = 'family'")
    az_km: float = _spec(400_000.0, "float", 100_000.0, 850_000.0, unit="km",
                         doc="Richardson amplitude A_z when reference = 'family'")
    start_phase: float = _spec(0.0, "float", 0.0, 1.0, hi_open=True, unit="periods",
                               doc="phase of the reference orbit at t = 0 (0: the x-z plane "
                                   "crossing of the printed initial conditions)")


class TaskConfig(_Section):
    """What the agent is asked to do, and for how long."""

    length_schedule: tuple = _spec(((0.0, 200.0),), "waypoints", 0.0, 1e9, unit="days, m",
                                   doc="waypoints [[t_days, length_m or [N lengths]], ...] of "
                                       "the scheduled tether lengths, t strictly increasing "
                                       "from 0; constant after the last one")
    interpolation: str = _spec("linear", "str", choices=("linear", "exponential"),
                               doc="between waypoints: linear (Eq. 26) or exponential "
                                   "(log-linear, Eq. 27)")
    horizon_days: float = _spec(360.0, "float", 0.0, 10_000.0, lo_open=True, unit="days",
                                doc="episode length; truncated afterwards")
    control_interval_days: float = _spec(1.0, "float", 0.0, 30.0, lo_open=True, unit="days",
                                         doc="time between actions (zero-order hold)")
    target_spin_nmean: float = _spec(10.0, "float", 0.0, 1e4, unit="n",
                                 doc="the spin theta' the reward asks for (0: none)")


class ActuatorConfig(_Section):
    """Reels and the parent's thruster."""

    max_reel_rate_m_s: float = _spec(1e-4, "float", 0.0, 100.0, lo_open=True, unit="m/s",
                                     doc="reel rate at action +-1")
    max_reel_accel_m_s2: float = _spec(2e-10, "float", 0.0, 10.0, lo_open=True,
                                       unit="m/s^2",
                                       doc="bound on the outward acceleration l'' > 0 (paying "
                                           "out faster, or braking a reel-in): over each "
                                           "interval the rate ramps linearly toward the "
                                           "command, at most this fast; T = m (l w^2 + tidal "
                                           "- l'') unloads a tether accelerated outward, so "
                                           "keep it below l (theta'+1)^2 n^2 (1e-9 m/s^2 at "
                                           "200 m, 10 n)")
    max_reel_inward_accel_m_s2: float | None = _spec(
        None, "float", 0.0, 10.0, lo_open=True, unit="m/s^2", optional=True,
        doc="bound on the inward acceleration -l'' > 0 (reeling in faster, or braking a "
            "payout), the reel's own hardware limit: it raises the tension, so the tension "
            "does not bound it; null: the same as max_reel_accel_m_s2 (a symmetric bound)")
    reel_governor: bool = _spec(True, "bool",
                                doc="tension governor: over each interval a reel never "
                                    "accelerates outward faster than keeps every tension at "
                                    "or above governor_min_tension_newton (it brakes, down to "
                                    "the inward limit, if it must); the agent still commands "
                                    "reel rates")
    governor_min_tension_newton: float = _spec(1e-11, "float", 0.0, 1e3, unit="N",
                                          doc="the tension margin the governor keeps at every "
                                              "integrator step of an interval")
    governor_max_length_ratio: float | None = _spec(
        None, "float", 1.0, 1e6, optional=True,
        doc="with reel_governor: the longest tether may be at most this many times the "
            "shortest (no payout beyond it, no reel-in of a tether already this much "
            "shorter than the longest); unequal lengths swing the parent about the centre "
            "of mass, which can slacken the short tether whatever its reel does; null: no "
            "limit")
    governor_reel_in_pace: float | None = _spec(
        None, "float", 0.0, 1e3, lo_open=True, optional=True,
        doc="with reel_governor: a reel-in may speed up, over an interval, by at most this "
            "many times the tension-safe outward acceleration (the tension the tether would "
            "carry at l'' = 0, per unit mass, capped at max_reel_accel_m_s2), the pace at "
            "which the tension can brake it again; braking a payout stays at the hardware "
            "limit (but see governor_payout_pace).  A fast reel-in the tension cannot brake "
            "runs on to the floor and spins "
            "the tether up by Coriolis (l^2 (theta'+1) is kept).  With the pace, the braking "
            "curve toward the floor assumes the static tension's mean over the path, "
            "(1 + l_min/l)/2 of the present one, not its value at the floor; null: the "
            "hardware limit and the floor's tension")
    governor_payout_pace: float | None = _spec(
        None, "float", 0.0, 1e3, lo_open=True, optional=True,
        doc="with reel_governor: while a reel's command still asks for a payout (its target "
            "ahead, or a positive rate command), the payout may slow down, over an interval, "
            "by at most this many times the tension-safe outward acceleration, the pace at "
            "which it can speed up again; a stop at the target or at a length limit still "
            "brakes at the hardware limit.  Where the outward acceleration is the tension's "
            "(a long static tether), a noisy policy otherwise loses in each dip of its "
            "payout command speed that takes days to regain; null: the hardware limit")
    min_tether_length_m: float = _spec(10.0, "float", 0.0, 1e9, lo_open=True, unit="m",
                                       doc="the reel stops paying in at this length")
    max_tether_length_m: float = _spec(1000.0, "float", 0.0, 1e9, lo_open=True, unit="m",
                                       doc="the reel stops paying out at this length")
    max_thrust_newton: float = _spec(1e-7, "float", 0.0, 10.0, unit="N",
                                doc="maximum parent thrust (|F| at |action| = 1); it must stay "
                                    "well below the tether tensions, ~1e-7 N at 200 m, 10 n")
    reel_command: str = _spec("rate", "str", choices=("rate", "target", "schedule"),
                              doc="what a reel action commands: 'rate', the reel rate "
                                  "(action x max_reel_rate_m_s); 'target', a length: the "
                                  "action maps linearly onto reel_target_range_m (-1 its "
                                  "low end, +1 its high end), the reel runs at (target - l)/"
                                  "reel_target_time_days within its rate limit and stops at "
                                  "the target (the target is a stop, as the length limits "
                                  "are, with the same braking curve; the tension governor "
                                  "may still reel in past it to keep a tether taut), so "
                                  "zero-mean exploration moves the mean target, not a "
                                  "ratchet of the rates; 'schedule', a target relative to "
                                  "the task's length schedule: action a asks for the "
                                  "scheduled length at the interval's end x (1 + (span - 1) "
                                  "a), or x span^a with reel_target_scale 'log' (span: "
                                  "reel_target_span; within the length limits), approached "
                                  "and stopped at as 'target' does, so action 0 follows the "
                                  "maneuver (late by the servo's lag) and an action error "
                                  "costs the same fraction of the length at every length")
    reel_target_range_m: tuple[float, float] | None = _spec(
        None, "range", 0.0, 1e9, unit="m", optional=True,
        doc="with reel_command 'target': the lengths actions -1 and +1 ask for, within "
            "[min_tether_length_m, max_tether_length_m]; null: those limits")
    reel_target_scale: str = _spec("linear", "str", choices=("linear", "log"),
                                   doc="with reel_command 'target' or 'schedule': how an "
                                       "action maps onto the target: 'linear', or 'log' "
                                       "(evenly in the logarithm of the length, so an action "
                                       "error costs the same fraction of the length at every "
                                       "length, as the success tolerance does; with 'target' "
                                       "action 0 then asks for the geometric mean of the "
                                       "range)")
    reel_target_span: float = _spec(1.5, "float", 1.0, 1e3, lo_open=True,
                                    doc="with reel_command 'schedule': action +1 asks "
                                        "for span x the scheduled length, -1 for (2 - span) "
                                        "x it ('linear') or 1/span x it ('log')")
    reel_target_time_days: float = _spec(15.0, "float", 0.0, 1e4, lo_open=True, unit="days",
                                         doc="with reel_command 'target': the time constant "
                                             "of the reel's approach to its target")
    thrust_frame: str = _spec("rotating", "str", choices=("rotating", "tether_line"),
                              doc="the parent's thrust action: 'rotating', a force in the "
                                  "rotating frame (x, y, z) x max_thrust_newton; "
                                  "'tether_line' (N = 2), only its part along the tether "
                                  "line u_1 - u_2, aimed at the line as it will be halfway "
                                  "through the interval, is fired: a force across a "
                                  "collinear pair turns its tethers oppositely (scissors "
                                  "it).  While the line turns by more than 1 rad per "
                                  "interval (a spin above ~58 n at a 1-day interval) the "
                                  "force is fired as commanded: a held force sweeps across "
                                  "the line and averages out.  A degenerate line (both "
                                  "subsatellites on one side) fires nothing")
    thrust_command: str = _spec("direct", "str", choices=("direct", "hold"),
                                doc="what the thrust action is: 'direct', the parent's "
                                    "force (thrust_frame's components x max_thrust_newton); "
                                    "'hold', a correction on the env's own station-keeping "
                                    "loop: each interval the env fires the periodic-LQR "
                                    "thrust that holds the formation's centre of mass on "
                                    "the reference (the classical controller's gains: 1 km, "
                                    "0.1 mm/s, half the maximum acceleration), adds the "
                                    "action's thrust x thrust_residual_share x "
                                    "max_thrust_newton, caps the sum at max_thrust_newton "
                                    "and so that no tension drops by more than 60 %, then "
                                    "fires it in thrust_frame.  An exploring agent then "
                                    "cannot push the parent off the unstable halo")
    thrust_residual_share: float = _spec(0.1, "float", 0.0, 1.0,
                                         doc="with thrust_command 'hold': the thrust the "
                                             "action commands at |action| = 1, as a "
                                             "fraction of max_thrust_newton (0: the thrust "
                                             "action is ignored)")
    governor_spacing_gain: float = _spec(0.0, "float", 0.0, 1e3,
                                         doc="with reel_governor, N = 2, reel_command "
                                             "'target' or 'schedule' and no spin_pump: the "
                                             "shield's damping rate [1/tau] of the pair's "
                                             "spacing; its differential reel rate x the "
                                             "servo's time constant moves the two targets "
                                             "apart (the spin pump's damper; within the rate "
                                             "and length limits, so a saturated common "
                                             "command leaves it no room; 0: off)")
    spin_pump: bool = _spec(False, "bool",
                            doc="with reel_command 'schedule': the env pumps the spin from "
                                "the tidal field with the reels, and the reel action sets "
                                "the mean length.  Each interval it aims every tether at "
                                "L (1 - e sin 2 theta), L the mean length the action's target "
                                "is approached by (the servo of reel_target_time_days), e = "
                                "spin_pump_depth x clip(2 (target_spin - spin)/target_spin, "
                                "0, 1) (the two tethers of a pair share sin 2 theta); damps "
                                "a pair's spacing by differential reeling "
                                "(spin_pump_spacing_gain); and keeps every reel's outward "
                                "acceleration below spin_pump_tension_share of the "
                                "worst-orientation tension and its inward one at "
                                "max_reel_accel_m_s2 (the pumping assumes a symmetric ramp). "
                                "The modulation and the damper fade out over "
                                "spin_pump_closeout_days before the horizon, ending "
                                "spin_pump_settle_days before it.  The classical "
                                "controller's laws, in the env: an exploring agent cannot "
                                "keep the phase-locked modulation the pumping needs")
    spin_pump_command: str = _spec("spin", "str", choices=("spin", "action"),
                                   doc="with spin_pump: what sets the modulation's depth: "
                                       "'spin', the shortfall below task.target_spin_nmean "
                                       "(above), faded out before the horizon; 'action', one "
                                       "more action component (the last, after the thrust) in "
                                       "[-1, 1]: e = spin_pump_depth x it, a negative one "
                                       "modulating in anti-phase (the pumping then spends "
                                       "angular momentum), never faded, so the dynamics do "
                                       "not depend on any goal")
    spin_pump_depth: float = _spec(0.15, "float", 0.0, 0.5,
                                   doc="with spin_pump: the relative length modulation e at a "
                                       "full spin shortfall (target_spin_nmean - spin >= "
                                       "target_spin_nmean/2)")
    spin_pump_spacing_gain: float = _spec(4.0, "float", 0.0, 1e3,
                                          doc="with spin_pump and N = 2: the damping rate "
                                              "[1/tau] the differential reel asks of the "
                                              "spacing error (0: off)")
    spin_pump_tension_share: float = _spec(0.6, "float", 0.0, 1.0, lo_open=True,
                                           doc="with spin_pump: the share of the "
                                               "worst-orientation tension per unit mass, l n^2 "
                                               "((theta'+1)^2 - 4), an outward reel "
                                               "acceleration may take")
    spin_pump_closeout_days: float = _spec(45.0, "float", 0.0, 1e5, unit="days",
                                           doc="with spin_pump: the modulation and the damper "
                                               "fade out linearly from this long before the "
                                               "horizon")
    spin_pump_settle_days: float = _spec(12.0, "float", 0.0, 1e5, unit="days",
                                         doc="with spin_pump: ... to zero this long before "
                                             "the horizon (below spin_pump_closeout_days)")


    @property
    def target_range(self) -> tuple[float, float]:
        """The lengths [m] reel actions -1 and +1 ask for with ``reel_command: target``:
        ``reel_target_range_m``, or the length limits where it is null."""
        if self.reel_target_range_m is not None:
            return tuple(self.reel_target_range_m)
        return (self.min_tether_length_m, self.max_tether_length_m)

    def target_of_action(self, action, scheduled_m=None):
        """The target length [m] a reel action in [-1, 1] asks for (``reel_command: target``,
        or ``schedule`` about the scheduled lengths ``scheduled_m`` [m] at the interval's
        end); the kernel's map, in SI, within the length limits."""
        u = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if self.reel_command == "schedule":
            if scheduled_m is None:
                raise ValueError("reel_command 'schedule' needs the scheduled lengths "
                                 "(scheduled_m)")
            span = self.reel_target_span
            factor = span ** u if self.reel_target_scale == "log" else 1.0 + (span - 1.0) * u
            return np.clip(np.asarray(scheduled_m, dtype=float) * factor,
                           self.min_tether_length_m, self.max_tether_length_m)
        lo, hi = self.target_range
        u = 0.5 * (u + 1.0)
        if self.reel_target_scale == "log":
            return lo * (hi / lo) ** u
        return lo + u * (hi - lo)

    def action_of_target(self, length_m, scheduled_m=None):
        """The reel action that asks for a target length [m]: the inverse of
        :meth:`target_of_action`, clipped to [-1, 1]."""
        length_m = np.maximum(np.asarray(length_m, dtype=float), 1e-300)
        if self.reel_command == "schedule":
            if scheduled_m is None:
                raise ValueError("reel_command 'schedule' needs the scheduled lengths "
                                 "(scheduled_m)")
            ratio = length_m / np.asarray(scheduled_m, dtype=float)
            span = self.reel_target_span
            a = (np.log(ratio) / np.log(span) if self.reel_target_scale == "log"
                 else (ratio - 1.0) / (span - 1.0))
            return np.clip(a, -1.0, 1.0)
        lo, hi = self.target_range
        if self.reel_target_scale == "log":
            u = np.log(length_m / lo) / np.log(hi / lo)
        else:
            u = (length_m - lo) / (hi - lo)
        return np.clip(2.0 * u - 1.0, -1.0, 1.0)


class RewardConfig(_Section):
    """The reward: a success bonus, and bounded shaping that can never outweigh it.

    Per episode the return is R = Q + P + F + T + S (see the env's docstring):

    - Q in [0, ``quality_budget``]: each step that does not terminate pays
      ``quality_budget``/H (H the horizon in steps) times 1 - (sum_k w_k bad_k)/(sum_k w_k),
      where each badness bad_k is in [0, 1] and the w_k are the ``*_weight`` keys below
      (relative weights: only their ratios matter);
    - P in [-``potential_budget``, ``potential_budget``]: potential-based shaping
      Phi(s') - Phi(s) toward the schedule and the halo (Ng, Harada & Russell 1999, with
      gamma = 1, so it telescopes to Phi(s_T) - Phi(s_0));
    - F in [0, ``final_length_budget``]: on the step that reaches the horizon, how close the
      lengths are to the final waypoint;
    - W in [0, ``waypoint_budget``]: on the first control step at or after each
      intermediate waypoint, how close the lengths are to it (0 in every task: a training
      setting);
    - T = -``termination_penalty`` on a terminating step (slack, collision, halo, numerics);
    - S = ``success_bonus`` on the last step of a successful episode (``info["is_success"]``).

    So a successful episode returns at least S - P_max and a failed one at most Q_max +
    P_max + F_max: with the defaults (10; 0.5 + 0.1 + 0.1 + 0.1 for the rest), two policies
    whose success rates differ by 10 points or more always rank by success, whatever else
    they do (10 x 0.1 > 0.5 + 2 x 0.1 + 0.1 + 0.1).
    """

    success_bonus: float = _spec(10.0, "float", 0.0, 1e6,
                                 doc="paid on the last step of a successful episode")
    quality_budget: float = _spec(0.5, "float", 0.0, 1e6,
                                  doc="the most the per-step terms can add up to over an "
                                      "episode (each surviving step pays up to budget/H)")
    potential_budget: float = _spec(0.1, "float", 0.0, 1e6,
                                    doc="scale of the shaping potential Phi in [-budget, 0] "
                                        "(half the schedule error, half the halo badness; "
                                        "with momentum_weight w, plus w x the missing "
                                        "angular momentum, over 1 + w)")
    final_length_budget: float = _spec(0.1, "float", 0.0, 1e6,
                                       doc="paid on the step that reaches the horizon: budget "
                                           "x (1 - mean length error to the final waypoint, "
                                           "e/(e + length_scale_m))")
    waypoint_budget: float = _spec(0.0, "float", 0.0, 1e6,
                                   doc="paid at the intermediate waypoints (split evenly among "
                                       "them), on the first control step at or after each: "
                                       "budget/K x (1 - mean length badness to it); 0 in every "
                                       "task, a training setting (train_reward): the success "
                                       "criterion checks a waypoint at one step, which the "
                                       "per-step terms hardly see")
    termination_penalty: float = _spec(0.1, "float", 0.0, 1e6,
                                       doc="cost of a terminating failure (slack, collision, "
                                           "halo limit, numerical failure)")
    spin_weight: float = _spec(0.2, "float", 0.0, 1e3,
                               doc="relative weight: shortfall of the mean spin below "
                                   "target_spin_nmean")
    spin_floor_weight: float = _spec(0.2, "float", 0.0, 1e3,
                                     doc="relative weight: barrier as the slowest tether's "
                                         "spin falls toward spin_floor_nmean")
    spin_floor_nmean: float = _spec(2.0, "float", 0.0, 1e4, lo_open=True, unit="n",
                                doc="spin floor of the barrier (which ramps from 2x this to "
                                    "1x); at theta = 90 deg the tension is m l n^2 "
                                    "((theta'+1)^2 - 4), zero at theta' = 1 n")
    plane_weight: float = _spec(0.2, "float", 0.0, 1e3,
                                doc="relative weight: out-of-plane angle phi_i - 90 deg")
    plane_scale_deg: float = _spec(10.0, "float", 0.0, 90.0, lo_open=True, unit="deg",
                                   doc="|phi - 90| at which the plane term saturates")
    config_weight: float = _spec(0.2, "float", 0.0, 1e3,
                                 doc="relative weight: in-plane spacing against 360/N deg")
    spacing_scale_deg: float = _spec(10.0, "float", 0.0, 180.0, lo_open=True, unit="deg",
                                     doc="spacing error at which the term saturates")
    halo_weight: float = _spec(0.1, "float", 0.0, 1e3,
                               doc="relative weight: parent deviation from the halo")
    halo_scale_km: float = _spec(100.0, "float", 0.0, 1e7, lo_open=True, unit="km",
                                 doc="deviation at which the distance half of the halo "
                                     "terms is half its weight")
    halo_mode_scale_km: float = _spec(0.5, "float", 0.0, 1e7, lo_open=True, unit="km",
                                      doc="|c| of the reference's unstable mode (x-equivalent "
                                          "deviation that grows on its own) at which the mode "
                                          "half of the halo terms is half its weight; about "
                                          "what the thruster can still catch")
    length_weight: float = _spec(0.2, "float", 0.0, 1e3,
                                 doc="relative weight: length error against the schedule")
    length_scale_m: float = _spec(20.0, "float", 0.0, 1e9, lo_open=True, unit="m",
                                  doc="length error e at which the length badness e/(e + "
                                      "scale) is one half")
    thrust_weight: float = _spec(0.02, "float", 0.0, 1e3,
                                 doc="relative weight: thrust used this step as a fraction of "
                                     "the maximum")
    reel_power_weight: float = _spec(0.01, "float", 0.0, 1e3,
                                     doc="relative weight: reel power |T_i l_i'| against max "
                                         "tension x max rate")
    reel_limit_weight: float = _spec(0.0, "float", 0.0, 1e3,
                                     doc="relative weight: the part of each reel command "
                                         "(over the full rate) that the length limits, the "
                                         "braking curve and the spread limit removed; 0 "
                                         "(off) in every shipped task, a training setting "
                                         "(train_reward): at a length floor any further "
                                         "reel-in command does the same, and this is the "
                                         "only term that tells a policy so")

    momentum_weight: float = _spec(0.0, "float", 0.0, 1e3,
                                   doc="weight in the shaping potential (where the schedule "
                                       "and the halo weigh 1/2 each) of the angular momentum "
                                       "the final spin criterion still needs: 1 - mean_i "
                                       "(l_i/l_f,i)^2 (theta_i'+1)/(min_final_spin_nmean + 1) "
                                       "in [0, 1], l_f,i the last waypoint's length; reeling "
                                       "keeps l^2 (theta'+1), so only the tidal torque "
                                       "changes it: pumping, and a swing at 2 theta (0: off)")

    @property
    def rank_margin(self) -> float:
        """success_bonus/10 minus the widest spread the shaping can give two episodes.

        Positive: a policy with a success rate 10 points higher always has the higher mean
        return (see the class docstring).
        """
        spread = (self.quality_budget + 2.0 * self.potential_budget
                  + self.final_length_budget + self.waypoint_budget
                  + self.termination_penalty)
        return 0.1 * self.success_bonus - spread


class SuccessConfig(_Section):
    """The mission's success criterion, checked by the env (``info["is_success"]`` on the last
    step) and read by the evaluator: every condition must hold.

    The episode must reach its horizon (no slack, collision, halo exit or numerical failure);
    the other conditions are the keys below.
    """

    length_tolerance_m: float = _spec(1.0, "float", 0.0, 1e9, unit="m",
                                      doc="every final length within max(this, "
                                          "length_tolerance_fraction x target) of the last "
                                          "waypoint; so is every length at an intermediate "
                                          "waypoint, at the first control step at or after "
                                          "its time")
    length_tolerance_fraction: float = _spec(0.02, "float", 0.0, 1.0,
                                             doc="relative length tolerance (see above)")
    max_phi_deviation_deg: float = _spec(20.0, "float", 0.0, 90.0, unit="deg",
                                         doc="largest |phi_i - 90 deg| of the episode, over "
                                             "every integrator step")
    max_spacing_error_deg: float = _spec(20.0, "float", 0.0, 180.0, unit="deg",
                                         doc="largest in-plane spacing error of the episode, "
                                             "over every integrator step")
    min_final_spin_nmean: float = _spec(1.0, "float", 0.0, 1e4, unit="n",
                                    doc="mean spin at the end at least this, when the "
                                        "scenario asks for spin (task.target_spin_nmean > 0); 1 n "
                                        "is what a tether across the tidal axis needs to stay "
                                        "taut")
    halo_tolerance_km: float = _spec(1000.0, "float", 0.0, 1e7, unit="km",
                                     doc="largest distance of the parent from the reference "
                                         "over the episode")


class TerminationConfig(_Section):
    """Limits whose violation ends the episode (``terminated``)."""

    slack_tension_newton: float = _spec(0.0, "float", 0.0, 1e3, unit="N",
                                   doc="a tether whose tension falls to or below this is slack")
    min_separation_m: float = _spec(5.0, "float", 0.0, 1e9, unit="m",
                                    doc="subsatellites closer than this have collided")
    max_halo_deviation_km: float = _spec(10_000.0, "float", 0.0, 1e7, lo_open=True, unit="km",
                                         doc="parent farther than this from the reference at "
                                             "the same phase has left the orbit")


class RandomizationConfig(_Section):
    """Reset-time draws (uniform); ``reset(options=...)`` overrides any of them for one episode.

    Half-widths draw +-value independently per axis or per tether; a range [lo, hi] draws one
    value for the episode (a single number in ``options`` fixes it).
    """

    injection_position_km: float = _spec(0.0, "float", 0.0, 1e5, unit="km",
                                         doc="half-width of the parent's position error per axis")
    injection_velocity_m_s: float = _spec(0.0, "float", 0.0, 100.0, unit="m/s",
                                          doc="half-width of the parent's velocity error per axis")
    theta_noise_deg: float = _spec(0.0, "float", 0.0, 180.0, unit="deg",
                                   doc="half-width of the in-plane angle perturbation")
    phi_noise_deg: float = _spec(0.0, "float", 0.0, 45.0, unit="deg",
                                 doc="half-width of the out-of-plane angle perturbation")
    theta_rate_noise_nmean: float = _spec(0.0, "float", 0.0, 1e3, unit="n",
                                      doc="half-width of the in-plane rate perturbation")
    phi_rate_noise_nmean: float = _spec(0.0, "float", 0.0, 1e3, unit="n",
                                    doc="half-width of the out-of-plane rate perturbation")
    spin_range_nmean: tuple | None = _spec(None, "range", -1e4, 1e4, unit="n", optional=True,
                                       doc="initial spin drawn from [lo, hi] (null: spin_nmean)")
    srp_area_spread: float = _spec(0.0, "float", 0.0, 0.99,
                                   doc="with srp_enabled: each body's sunward area is scaled "
                                       "by 1 + U(-spread, spread) per episode (an "
                                       "area-to-mass spread between the bodies)")
    mass_ratio_range: tuple | None = _spec(None, "range", 0.0, 1.0, lo_open=True, hi_open=True,
                                           optional=True,
                                           doc="every subsatellite's mu_i = m_i/m drawn (one "
                                               "value) from [lo, hi], total mass kept; null: "
                                               "from the masses")


class SRPConfig(_Section):
    """Solar radiation pressure, a cannonball model per body (``tether_gym.physics.srp``):
    a_b = C_r,b A_b P / m_b away from the Sun (+x).  Off in the paper's scenarios."""

    srp_enabled: bool = _spec(False, "bool", doc="apply solar radiation pressure to every body")
    srp_include_mean: bool = _spec(False, "bool",
                                   doc="also apply the formation's mean SRP acceleration, which "
                                       "moves the whole formation off the SRP-free reference "
                                       "halo (L2's equilibrium moves ~200 km for 1 m^2 per 100 "
                                       "kg, far beyond what 1e-7 N holds); false: only each "
                                       "body's difference from the mean, as on an "
                                       "SRP-displaced reference orbit")
    solar_pressure_n_m2: float = _spec(4.4536e-6, "float", 0.0, 1e-3, unit="N/m^2",
                                       doc="radiation pressure at the formation: 1361 W/m^2 / c "
                                           "at 1.01 AU (Sun-Earth L2)")
    parent_area_m2: float = _spec(1.0, "float", 0.0, 1e4, unit="m^2",
                                  doc="the parent's cross-section facing the Sun")
    sub_areas_m2: tuple = _spec(1.0, "floats", 0.0, 1e4, unit="m^2", per_tether=True,
                                doc="each subsatellite's cross-section facing the Sun")
    parent_reflectivity: float = _spec(1.3, "float", 0.0, 2.0,
                                       doc="the parent's C_r (1: absorbing, 2: a flat mirror)")
    sub_reflectivity: tuple = _spec(1.3, "floats", 0.0, 2.0, per_tether=True,
                                    doc="each subsatellite's C_r")


class PhysicsConfig(_Section):
    """Model and integrator."""

    equations: str = _spec("corrected", "str", choices=("corrected", "paper", "paper-errata"),
                           doc="'corrected' (default), or Eq. 12 with Appendix A exactly as "
                               "printed ('paper'); see docs/physics.md")
    rtol: float = _spec(1e-10, "float", 1e-14, 1e-3, doc="DOP853 relative tolerance")
    atol: float = _spec(1e-13, "float", 1e-18, 1e-3, doc="DOP853 absolute tolerance")
    max_steps_per_interval: int = _spec(2_000_000, "int", 10, 100_000_000,
                                        doc="integrator steps allowed in one control interval "
                                            "before the step fails (numerical failure)")


class GoalConfig(_Section):
    """Goal-conditioned reconfiguration (``goal_enabled``): each episode draws a taut start and a
    goal (per-tether lengths and a spin) from the physics of reeling and tidal pumping, and a
    time budget for it; the observation becomes Gymnasium's goal dict (or its flat form).

    The start: a mean length log-uniform in ``goal_length_range_m``, each tether within
    ``goal_max_length_ratio`` of the other(s), the spin from ``randomization.spin_range_nmean``.
    The goal: a mean-length factor log-uniform in [1/max_length_factor, max_length_factor],
    each tether within the same factor of its start, the same spread and range; the angular
    momentum h = l^2 (theta'+1) of the natural (reeling-only) spin, changed by a fraction in
    ``goal_momentum_fraction_range`` of what pumping supplies over a pumping time drawn in
    [0, ``goal_max_pump_days``], at the longer of the start and goal lengths, at depth
    ``goal_pump_efficiency`` x the smaller of spin_pump_depth and what the outward reel
    acceleration bound allows there (goal.pump_depth_limit).  A goal whose spin falls
    outside ``goal_spin_range_nmean`` is drawn again.  The budget: (reeling time + pumping
    time) x ``goal_budget_margin`` + ``goal_settle_days``, at most task.horizon_days
    (docs/environments.md, "Goal-conditioned reconfiguration").
    """

    goal_enabled: bool = _spec(False, "bool",
                               doc="goal-conditioned episodes (needs N = 2, spin_pump with "
                                   "spin_pump_command 'action' and reel_command 'schedule')")
    goal_observation: str = _spec("dict", "str", choices=("dict", "flat"),
                             doc="'dict': {observation, achieved_goal, desired_goal} "
                                 "(HER, Gymnasium-Robotics' convention); 'flat': the "
                                 "observation followed by the goal's encoded errors, for "
                                 "on-policy algorithms")
    goal_length_range_m: tuple = _spec((50.0, 500.0), "range", 0.0, 1e9, lo_open=True, unit="m",
                                  doc="every start and goal length lies in [lo, hi]")
    goal_max_length_factor: float = _spec(4.0, "float", 1.0, 100.0, lo_open=True,
                                     doc="each goal length within this factor of its start, "
                                         "either way")
    goal_max_length_ratio: float = _spec(1.4, "float", 1.0, 10.0,
                                    doc="longest / shortest tether of a start or a goal (keep "
                                        "it below actuators.governor_max_length_ratio)")
    goal_spin_range_nmean: tuple = _spec((8.0, 200.0), "range", -1e4, 1e4, unit="n",
                                    doc="the goal spin theta' (the tethers' mean) lies in "
                                        "[lo, hi]: below ~4 n a tether no longer turns "
                                        "through the tidal axis, above the cap the steps cost "
                                        "more")
    goal_spin_tolerance: float = _spec(0.15, "float", 0.0, 10.0, lo_open=True,
                                  doc="the goal's inertial spin theta'+1 is reached within "
                                      "this relative band (|ln((s+1)/(s*+1))| <= "
                                      "ln(1 + tol)); the tidal field swings a slow tether's "
                                      "spin by ~(g/2)/(theta'+1)^2, 7 % at 8 n")
    goal_momentum_fraction_range: tuple = _spec((-1.0, 1.0), "range", -1.0, 1.0,
                                           doc="the goal's change of angular momentum, as a "
                                               "fraction of what the pumping supplies in the "
                                               "drawn pumping time (negative: spin removed)")
    goal_max_pump_days: float = _spec(150.0, "float", 0.0, 1e5, unit="days",
                                 doc="pumping times are drawn in [0, this]")
    goal_pump_efficiency: float = _spec(0.5, "float", 0.0, 1.0, lo_open=True,
                                   doc="the share of the first-order pumping rate "
                                       "(physics.pumping, with the halo's mean gravity "
                                       "gradient) at the deepest modulation the reel allows "
                                       "that the goal distribution assumes")
    goal_budget_margin: float = _spec(1.5, "float", 1.0, 100.0,
                                 doc="the budget is this many times the reeling plus the "
                                     "pumping time, plus settle_days")
    goal_settle_days: float = _spec(20.0, "float", 0.0, 1e5, unit="days",
                               doc="added to every budget")
    goal_potential_budget: float = _spec(2.0, "float", 0.0, 1e6,
                                    doc="the goal potential's range: the reward's shaping "
                                        "term pays its change toward the goal")
    goal_reached_budget: float = _spec(1.0, "float", 0.0, 1e6,
                                  doc="paid over a whole budget for steps at the goal (each "
                                      "step within the tolerances and the constraints pays "
                                      "this / the budget's steps)")
    goal_success_bonus: float = _spec(150.0, "float", 0.0, 1e6,
                                 doc="paid on the last step of a successful episode: at the "
                                     "goal at the end of the budget, every constraint held")


SECTIONS: dict[str, type[_Section]] = {
    "formation": FormationConfig,
    "orbit": OrbitConfig,
    "task": TaskConfig,
    "actuators": ActuatorConfig,
    "reward": RewardConfig,
    "success": SuccessConfig,
    "termination": TerminationConfig,
    "randomization": RandomizationConfig,
    "srp": SRPConfig,
    "goal": GoalConfig,
    "physics": PhysicsConfig,
}
#: Top-level keys allowed besides the sections.
META_KEYS = ("name", "description")

#: leaf name -> section name (leaf names are unique across sections).
LEAF_SECTION: dict[str, str] = {}
for _sec, _cls in SECTIONS.items():
    for _name in _cls.model_fields:
        assert _name not in LEAF_SECTION, _name
        LEAF_SECTION[_name] = _sec


def _range_text(meta) -> str:
    if meta["kind"] == "bool":
        return "true or false"
    if meta["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    if meta["kind"] == "waypoints":
        return f"times [0, 1e+05] days, lengths (0, {meta['hi']:g}] m"
    lo, hi = meta["lo"], meta["hi"]
    left = "(" if meta["lo_open"] else "["
    right = ")" if meta["hi_open"] else "]"
    unit = f" {meta['unit']}" if meta["unit"] else ""
    return f"{left}{lo:g}, {hi:g}{right}{unit}"


def _expected(meta) -> str:
    kind, rng = meta["kind"], _range_text(meta)
    return {"float": f"a number in {rng}", "int": f"an integer in {rng}",
            "bool": "true or false", "str": f"a string, {rng}",
            "floats": f"a number or a list of numbers in {rng}",
            "range": f"[lo, hi] within {rng}" + (" or null" if meta["optional"] else ""),
            "waypoints": "a list of [t_days, length_m or [lengths_m]] pairs, "
                         f"{rng}"}[kind]


_BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal",
                 "finite_number")


def _key_text(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _config_error(exc: ValidationError, prefix: str = "",
                  section: type[_Section] | None = None) -> ConfigError:
    """pydantic's first error as a :class:`ConfigError` naming the key, the value and the
    allowed range (``prefix`` replaces the section in the key, e.g. ``options``)."""
    err = exc.errors()[0]
    cause = (err.get("ctx") or {}).get("error")
    loc = tuple(err["loc"])
    if isinstance(cause, ConfigError):  # a cross-field rule: its message is complete
        return cause
    if section is None:
        sec = SECTIONS.get(loc[0]) if loc else None
        leaf = loc[1] if len(loc) > 1 else None
        key = _key_text(loc)
    else:
        sec, leaf = section, loc[0] if loc else None
        key = f"{prefix}[{leaf!r}]" + _key_text((0, *loc[1:]))[3:]
    meta = sec.settings().get(leaf) if sec is not None and isinstance(leaf, str) else None
    value = err.get("input")
    kind = err["type"]
    if meta is None:  # name / description, or a key that is not a setting
        if kind == "extra_forbidden":
            return ConfigError(f"unknown key {key}")
        return ConfigError(f"{key} = {value!r}: {err['msg']}")
    if kind == "missing" and isinstance(loc[-1], int):  # a tuple too short: name the whole
        key = key[: key.rindex("[")]
    shown = "null" if value is None else repr(value)
    if kind in _BOUND_ERRORS:
        allowed = _range_text(meta)
        if meta["kind"] == "waypoints":  # [i][0] a time, [i][1][j] a length
            allowed = ("[0, 1e+05] days" if len(loc) == 4 and loc[-1] == 0
                       else f"(0, {meta['hi']:g}] m")
        return ConfigError(f"{key} = {shown} is out of range: allowed {allowed}")
    if kind == "literal_error":
        return ConfigError(f"{key} = {shown} is not allowed: expected {_range_text(meta)}")
    if kind == "too_short":
        return ConfigError(f"{key} = {shown} is empty: expected {_expected(meta)}")
    if kind in ("value_error", "assertion_error") and cause is not None:
        return ConfigError(f"{key} = {shown} {cause}")
    if value is None:
        return ConfigError(f"{key} = null is not allowed: expected {_expected(meta)}")
    return ConfigError(f"{key} = {shown} has the wrong type: expected {_expected(meta)}")


#: keys renamed when the unit suffixes were made unambiguous (``_n`` meant both the mean motion
#: and the newton): ``_nmean`` is the mean-motion unit n, ``_newton`` the force unit
RENAMED_KEYS: dict[str, str] = {
    f"{stem}_n": f"{stem}_nmean" for stem in (
        "spin", "target_spin", "spin_range", "spin_floor", "theta_rate_noise", "phi_rate_noise",
        "min_final_spin", "phi_rate")
} | {f"{stem}_n": f"{stem}_newton" for stem in (
    "max_thrust", "governor_min_tension", "slack_tension")}


def _suggest(key: str, allowed) -> str:
    if key in RENAMED_KEYS and RENAMED_KEYS[key] in allowed:
        return (f" ({key!r} was renamed {RENAMED_KEYS[key]!r}: the suffix _nmean is the mean "
                "motion n, _newton the newton)")
    close = difflib.get_close_matches(key, list(allowed), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _plain_values(body):
    """numpy arrays and scalars in a section as lists and Python numbers (so that an array of
    N lengths is N values, as a list is; anything else is left for the checks)."""
    if not isinstance(body, Mapping):
        return body
    out = {}
    for key, value in body.items():
        if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
            value = value.tolist()
        out[key] = value
    return out


def _broadcast(key: str, values, n: int):
    """A raw per-tether value (a number, or a list of 1 or N) as N values; anything else is
    left for the field's own check."""
    if _is_number(values):
        return [values] * n
    if isinstance(values, list | tuple):
        if len(values) == 1:
            return list(values) * n
        if len(values) != n and values:
            raise ConfigError(f"{key} has {len(values)} entries but the formation has N = {n} "
                              "tethers (len(formation.sub_masses_kg)); give 1 or N values")
    return values


#: the settings marked ``per_tether``, per section (broadcast to N before validation)
_PER_TETHER = {sec: [k for k, m in cls.settings().items() if m["per_tether"]]
               for sec, cls in SECTIONS.items()}


class ScenarioConfig(BaseModel):
    """A complete, validated scenario.  Build it with :func:`load_scenario`."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    name: str = Field("formation", strict=True, description="the scenario's name")
    description: str = Field("", strict=True, description="one line on what it is for")
    formation: FormationConfig = Field(default_factory=FormationConfig)
    orbit: OrbitConfig = Field(default_factory=OrbitConfig)
    task: TaskConfig = Field(default_factory=TaskConfig)
    actuators: ActuatorConfig = Field(default_factory=ActuatorConfig)
    reward: RewardConfig = Field(default_factory=RewardConfig)
    success: SuccessConfig = Field(default_factory=SuccessConfig)
    termination: TerminationConfig = Field(default_factory=TerminationConfig)
    randomization: RandomizationConfig = Field(default_factory=RandomizationConfig)
    srp: SRPConfig = Field(default_factory=SRPConfig)
    goal: GoalConfig = Field(default_factory=GoalConfig)
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)

    @model_validator(mode="before")
    @classmethod
    def _broadcast_per_tether(cls, data: Any) -> Any:
        """Per-tether values (one number or N) become N values, N = len(sub_masses_kg)."""
        if not isinstance(data, Mapping):
            return data
        data = {k: (v.model_dump() if isinstance(v, BaseModel) else _plain_values(v))
                for k, v in data.items()}
        formation = data.get("formation", {})
        if not isinstance(formation, Mapping):
            return data
        masses = formation.get("sub_masses_kg", FormationConfig.defaults()["sub_masses_kg"])
        n = 1 if _is_number(masses) else len(masses) if isinstance(masses, list | tuple) \
            else None
        if n is None or n == 0:
            return data
        if n > MAX_TETHERS:
            raise ConfigError(f"formation.sub_masses_kg has {n} entries: allowed "
                              f"1..{MAX_TETHERS} subsatellites")
        for sec, keys in _PER_TETHER.items():
            body = data.get(sec, {})
            if not isinstance(body, Mapping):
                continue
            body = dict(body)
            defaults = SECTIONS[sec].defaults()
            for key in keys:
                body[key] = _broadcast(f"{sec}.{key}", body.get(key, defaults[key]), n)
            data[sec] = body
        task = data.get("task", {})
        wps = task.get("length_schedule", TaskConfig.defaults()["length_schedule"]) \
            if isinstance(task, Mapping) else None
        if isinstance(wps, list | tuple):
            data["task"] = {**task, "length_schedule": [
                [wp[0], _broadcast(f"task.length_schedule[{i}][1]", wp[1], n)]
                if isinstance(wp, list | tuple) and len(wp) == 2 else wp
                for i, wp in enumerate(wps)]}
        return data

    @model_validator(mode="after")
    def _cross_check(self) -> ScenarioConfig:
        """Checks that involve several keys."""
        n = self.n_tethers
        a, f = self.actuators, self.formation
        if a.min_tether_length_m >= a.max_tether_length_m:
            raise ConfigError(f"actuators.min_tether_length_m = {a.min_tether_length_m!r} must "
                              "be below actuators.max_tether_length_m = "
                              f"{a.max_tether_length_m!r}")
        lim = f"[{a.min_tether_length_m:g}, {a.max_tether_length_m:g}] m (actuators.min/max_" \
              "tether_length_m)"
        for i, length in enumerate(f.tether_length_m):
            if not a.min_tether_length_m <= length <= a.max_tether_length_m:
                raise ConfigError(f"formation.tether_length_m[{i}] = {length!r} is out of "
                                  f"range: allowed {lim}")
        for i, (_, ls) in enumerate(self.task.length_schedule):
            for j, length in enumerate(ls):
                if not a.min_tether_length_m <= length <= a.max_tether_length_m:
                    raise ConfigError(f"task.length_schedule[{i}][1][{j}] = {length!r} is out "
                                      f"of range: allowed {lim}")
        if a.reel_target_range_m is not None:
            lo_t, hi_t = a.reel_target_range_m
            if not (a.min_tether_length_m <= lo_t < hi_t <= a.max_tether_length_m):
                raise ConfigError(f"actuators.reel_target_range_m = {list(a.reel_target_range_m)!r}"
                                  f" is out of range: allowed lo < hi within {lim}")
        if (a.reel_command == "schedule" and a.reel_target_scale == "linear"
                and a.reel_target_span > 2.0):
            raise ConfigError(f"actuators.reel_target_span = {a.reel_target_span!r} is out of "
                              "range for reel_target_scale 'linear': allowed (1, 2] (action "
                              "-1 asks for (2 - span) x the schedule); a larger span needs "
                              "reel_target_scale 'log'")
        if a.governor_spacing_gain > 0.0:
            why = ("the spin pump has its own damper" if a.spin_pump else
                   f"it damps a pair, and the formation has {n} tethers" if n != 2 else
                   "it shifts reel targets, and reel_command 'rate' has none"
                   if a.reel_command == "rate" else "")
            if why:
                raise ConfigError(f"actuators.governor_spacing_gain = "
                                  f"{a.governor_spacing_gain!r} needs N = 2 tethers, "
                                  "reel_command 'target' or 'schedule' and no spin_pump: "
                                  f"{why}; set it to 0")
        if a.spin_pump and a.reel_command != "schedule":
            raise ConfigError(f"actuators.spin_pump = true needs actuators.reel_command = "
                              f"'schedule' (the action sets the mean length relative to the "
                              f"schedule), not {a.reel_command!r}")
        if a.spin_pump and a.spin_pump_settle_days >= a.spin_pump_closeout_days:
            raise ConfigError(f"actuators.spin_pump_settle_days = {a.spin_pump_settle_days!r} "
                              "is out of range: allowed below actuators.spin_pump_closeout_days "
                              f"= {a.spin_pump_closeout_days!r}")
        g = self.goal
        if g.goal_enabled:
            need = []
            if n != 2:
                need.append(f"N = 2 tethers (this formation has {n})")
            if a.reel_command != "schedule":
                need.append(f"actuators.reel_command 'schedule' (not {a.reel_command!r}): "
                            "the actions are relative to the start lengths")
            if not (a.spin_pump and a.spin_pump_command == "action"):
                need.append("actuators.spin_pump true with spin_pump_command 'action' (the "
                            "dynamics must not depend on the goal, which HER relabels)")
            sched = self.task.length_schedule
            if len(sched) != 1:
                need.append("a constant task.length_schedule (one waypoint, the reference the "
                            "start lengths scale)")
            rw = self.reward
            paid = [k for k in ("potential_budget", "final_length_budget", "waypoint_budget",
                                "success_bonus") if getattr(rw, k) != 0.0]
            if paid:
                need.append("reward." + ", reward.".join(paid) + " = 0 (the goal's budgets "
                            "take their places: goal_potential_budget, goal_reached_budget, "
                            "goal_success_bonus)")
            if need:
                raise ConfigError("goal.goal_enabled = true needs " + "; ".join(need))
            lo, hi = g.goal_length_range_m
            if not (a.min_tether_length_m <= lo < hi <= a.max_tether_length_m):
                raise ConfigError(f"goal.goal_length_range_m = {list(g.goal_length_range_m)!r} "
                                  f"is out of range: allowed lo < hi within {lim}")
            ratio = a.governor_max_length_ratio
            if a.reel_governor and ratio is not None and g.goal_max_length_ratio >= ratio:
                raise ConfigError(f"goal.goal_max_length_ratio = {g.goal_max_length_ratio!r} is "
                                  "out of range: allowed below "
                                  "actuators.governor_max_length_ratio = "
                                  f"{ratio!r} (the shield's spread limit)")
            if g.goal_spin_range_nmean[0] <= -1.0:
                raise ConfigError(f"goal.goal_spin_range_nmean = "
                                  f"{list(g.goal_spin_range_nmean)!r} is out of range: allowed "
                                  "lo > -1 n (a positive inertial spin)")
            if self.randomization.spin_range_nmean is None and self.formation.spin_nmean <= -1:
                raise ConfigError("goal.goal_enabled needs a positive inertial start spin")
        if a.thrust_frame == "tether_line" and n != 2:
            raise ConfigError(f"actuators.thrust_frame = 'tether_line' needs a pair of "
                              f"tethers (N = 2), this formation has N = {n}: allowed "
                              "'rotating'")
        steps = self.task.horizon_days / self.task.control_interval_days
        if steps > 1_000_000:
            raise ConfigError(f"task.horizon_days / task.control_interval_days = {steps:.0f} "
                              "steps: allowed at most 1,000,000 steps per episode")
        mrr = self.randomization.mass_ratio_range
        if mrr is not None and mrr[1] * n >= 1.0:
            raise ConfigError(f"randomization.mass_ratio_range = {list(mrr)!r} is out of range: "
                              f"with N = {n} subsatellites allowed mu_i < 1/N = {1.0 / n:.4g} "
                              "(the parent keeps some mass)")
        if self.orbit.reference == "l2_point" and self.orbit.start_phase != 0.0:
            raise ConfigError(f"orbit.start_phase = {self.orbit.start_phase!r} is not allowed "
                              "with orbit.reference = 'l2_point' (a fixed point has no phase): "
                              "allowed 0")
        return self

    @property
    def n_tethers(self) -> int:
        return len(self.formation.sub_masses_kg)

    @property
    def rank_margin(self) -> float:
        """The scenario's ranking margin: :attr:`RewardConfig.rank_margin`, and with goal-
        conditioned episodes the same with the goal's budgets (its success bonus, twice its
        potential's range, its pay at the goal) in place of the reward section's (which the
        goal scenarios must set to 0).  Positive: a policy with a success rate 10 points higher
        always has the higher mean return."""
        rw, g = self.reward, self.goal
        if not g.goal_enabled:
            return rw.rank_margin
        spread = (rw.quality_budget + 2.0 * g.goal_potential_budget + g.goal_reached_budget
                  + rw.termination_penalty)
        return 0.1 * g.goal_success_bonus - spread

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (lists, floats, strings) that :func:`load_scenario` reads back."""

        def plain(v, collapse=False):
            if isinstance(v, tuple):
                if collapse and len(v) > 1 and all(_is_number(x) for x in v) \
                        and len(set(v)) == 1:
                    return v[0]  # equal per-tether values: one number broadcasts to any N
                return [plain(x, collapse) for x in v]
            return v

        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for sec, cls in SECTIONS.items():
            obj = getattr(self, sec)
            body = {}
            for key, meta in cls.settings().items():
                v = getattr(obj, key)
                if meta["kind"] == "waypoints":
                    body[key] = [[t, plain(ls, True)] for t, ls in v]
                else:
                    body[key] = plain(v, meta["per_tether"])
            out[sec] = body
        return out

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    def replace(self, **overrides) -> ScenarioConfig:
        """A new validated config with leaf-key or section overrides applied."""
        return build_config(self.to_dict(), overrides)


def with_options(section: _Section, options: Mapping, prefix: str = "options",
                 what: str = "option") -> _Section:
    """``section`` with some of its settings replaced, validated (a bad value raises
    :class:`ConfigError` naming ``prefix[key]``); what ``reset(options=...)`` uses."""
    cls = type(section)
    settings = cls.settings()
    for key in options:
        if key not in settings:
            raise ConfigError(f"unknown {what} {key!r}{_suggest(key, settings)}; "
                              f"allowed: {', '.join(settings)}")
    try:
        return cls.model_validate({**section.model_dump(), **options})
    except ValidationError as exc:
        raise _config_error(exc, prefix, cls) from None


def _read_yaml(path: Path) -> dict:
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read scenario file {str(path)!r}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{str(path)!r} is not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{str(path)!r} must hold a mapping of sections, got "
                          f"{type(data).__name__}")
    return data


def _merge(base: dict, data: Mapping, origin: str) -> None:
    """Merge a nested mapping of sections into ``base`` (checking section and key names)."""
    for sec, body in data.items():
        if sec in META_KEYS:
            if not isinstance(body, str):
                raise ConfigError(f"{sec} = {body!r} has the wrong type: expected a string")
            base[sec] = body
            continue
        if sec not in SECTIONS:
            hint = _suggest(sec, list(SECTIONS) + list(META_KEYS))
            raise ConfigError(f"unknown section {sec!r} in {origin}{hint}; allowed: "
                              f"{', '.join(list(SECTIONS) + list(META_KEYS))}")
        if not isinstance(body, Mapping):
            raise ConfigError(f"section {sec!r} in {origin} must be a mapping, got {body!r}")
        allowed = list(SECTIONS[sec].model_fields)
        for key, value in body.items():
            if key not in allowed:
                raise ConfigError(f"unknown key {sec}.{key} in {origin}{_suggest(key, allowed)}"
                                  f"; allowed keys of {sec!r}: {', '.join(allowed)}")
            base.setdefault(sec, {})[key] = value


def _overrides_to_sections(overrides: Mapping) -> dict:
    nested: dict = {}
    for key, value in overrides.items():
        if key in SECTIONS:
            if not isinstance(value, Mapping):
                raise ConfigError(f"override {key}={value!r} must be a dict of {key} keys")
            nested.setdefault(key, {}).update(value)
        elif key in META_KEYS:
            nested[key] = value
        elif key in LEAF_SECTION:
            nested.setdefault(LEAF_SECTION[key], {})[key] = value
        else:
            raise ConfigError(f"unknown setting {key!r}{_suggest(key, LEAF_SECTION)}; "
                              "settings are the leaf keys of the sections "
                              f"{', '.join(SECTIONS)} (see tether_gym.envs.config)")
    return nested


def build_config(data: Mapping | None = None, overrides: Mapping | None = None,
                 origin: str = "config") -> ScenarioConfig:
    """Validate nested ``data`` (as in a YAML file) plus flat/section ``overrides``."""
    merged: dict = {}
    _merge(merged, data or {}, origin)
    _merge(merged, _overrides_to_sections(overrides or {}), "keyword overrides")
    try:
        return ScenarioConfig.model_validate(merged)
    except ValidationError as exc:
        raise _config_error(exc) from None


def resolve_scenario_path(scenario: str | os.PathLike) -> Path:
    """A shipped scenario name (``halo_deployment``) or a path to a YAML file."""
    s = str(scenario)
    if s.endswith((".yaml", ".yml")) or os.sep in s or "/" in s:
        return Path(s)
    path = SCENARIO_DIR / f"{s}.yaml"
    if not path.exists():
        raise ConfigError(f"unknown scenario {s!r}{_suggest(s, scenario_names())}; shipped "
                          f"scenarios: {', '.join(scenario_names())}, or give a .yaml path")
    return path


def _scenario_file_data(path: Path, _seen: tuple[Path, ...] = ()) -> dict:
    """A scenario file's settings, with those of the file its ``base:`` names under them (a
    shipped scenario name, or a path relative to the file), recursively."""
    data = _read_yaml(path)
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f"base = {base!r} in {str(path)!r} has the wrong type: expected a "
                          "shipped scenario name or a .yaml path")
    if base.endswith((".yaml", ".yml")) or "/" in base or os.sep in base:
        base_path = Path(base) if Path(base).is_absolute() else path.parent / base
        if not base_path.is_file():
            raise ConfigError(f"base = {base!r} in {str(path)!r}: no such file "
                              f"({base_path})")
    else:
        base_path = resolve_scenario_path(base)
    key = base_path.resolve()
    if key in _seen or key == path.resolve():
        raise ConfigError(f"base = {base!r} in {str(path)!r}: a cycle of base files "
                          f"({' -> '.join(p.name for p in (*_seen, path.resolve(), key))})")
    merged: dict = {}
    _merge(merged, _scenario_file_data(base_path, (*_seen, path.resolve())),
           repr(str(base_path)))
    _merge(merged, data, repr(str(path)))
    return merged


def load_scenario(scenario: str | os.PathLike | None = None,
                  config: str | os.PathLike | Mapping | ScenarioConfig | None = None,
                  **overrides) -> ScenarioConfig:
    """Build a validated :class:`ScenarioConfig`.

    Args:
        scenario: a shipped scenario name (see :func:`scenario_names`) or a YAML path; its
            settings are applied first.  A file may name another as ``base:`` (a shipped
            scenario name or a path relative to it): the base's settings come first, the
            file's on top (a task version that changes a few settings of another).
        config: a YAML path, a nested dict or a ScenarioConfig applied on top of ``scenario``
            (what ``gymnasium.make("TetherGym/Formation-v1", config="my.yaml")`` passes).
        **overrides: leaf keys (``horizon_days=30``) or whole sections (``reward={...}``).
    """
    merged: dict = {}
    if scenario is not None:
        path = resolve_scenario_path(scenario)
        _merge(merged, _scenario_file_data(path), repr(str(path)))
    if config is not None:
        if isinstance(config, ScenarioConfig):
            data, origin = config.to_dict(), "config object"
        elif isinstance(config, Mapping):
            data, origin = config, "config dict"
        elif isinstance(config, str | os.PathLike):
            path = resolve_scenario_path(config)
            data, origin = _scenario_file_data(path), repr(str(path))
        else:
            raise ConfigError(f"config = {config!r} has the wrong type: expected a YAML path, "
                              "a dict or a ScenarioConfig")
        _merge(merged, data, origin)
    return build_config(merged, overrides, origin="scenario")


def template_yaml() -> str:
    """``configs/scenarios/formation.yaml``: every key with its default and its meaning."""
    d = build_config({}).to_dict()
    lines = [
        "# TetherGym/Formation-v1: every setting with its default, generated by",
        "# tether_gym.envs.config.template_yaml() (a test keeps this file equal to it).",
        "# Copy it, change what you need, and pass it:",
        "#   gymnasium.make('TetherGym/Formation-v1', config='my.yaml')",
        "# A file may set any subset of these keys; the others keep these defaults.",
        "name: formation",
        "description: everything from a config file or keyword arguments",
    ]
    for sec, cls in SECTIONS.items():
        lines.append(f"{sec}:")
        for key, meta in cls.settings().items():
            unit = meta["unit"]
            lines.append(f"  # {meta['doc']}" + (f" [{unit}]" if unit else ""))
            val = yaml.safe_dump(d[sec][key], default_flow_style=True).strip()
            val = val.removesuffix("...").strip()
            lines.append(f"  {key}: {val}")
    return "\n".join(lines) + "\n"


def describe() -> str:
    """Markdown table of every setting: key, default, allowed range, meaning."""
    lines = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for sec, cls in SECTIONS.items():
        defaults = cls.defaults()
        for key, m in cls.settings().items():
            allowed = _range_text(m) if m["kind"] not in ("waypoints",) else "see doc"
            lines.append(f"| `{sec}.{key}` | `{defaults[key]!r}` | {allowed} | {m['doc']} |")
    return "\n".join(lines)


#: where :func:`json_schema` is kept (a test keeps the file equal to it)
SCHEMA_PATH = SCENARIO_DIR.parent / "scenario.schema.json"


def json_schema() -> str:
    """JSON Schema (draft 2020-12) of a scenario YAML file, generated from the models.

    Every setting has its description, its bounds and, as ``x-unit``, its unit; editors that
    read JSON Schema for YAML (e.g. the YAML language server: ``# yaml-language-server:
    $schema=../scenario.schema.json``) complete and check the keys.  The per-tether broadcast
    and the cross-field rules are not expressible in it; :func:`load_scenario` checks them.
    """
    schema = ScenarioConfig.model_json_schema(mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "tether-gym scenario"
    schema["properties"]["base"] = {
        "type": "string", "title": "Base",
        "description": "a scenario whose settings come first (a shipped scenario name, or a "
                       ".yaml path relative to this file); this file's settings go on top"}
    return json.dumps(schema, indent=1, sort_keys=True) + "\n"


__all__ = [
    "ConfigError", "ScenarioConfig", "load_scenario", "build_config", "scenario_names",
    "describe", "template_yaml", "SECTIONS", *[c.__name__ for c in SECTIONS.values()],
]


if __name__ == "__main__":
    print(describe())
