"""A classical closed-loop controller of the formation: periodic-LQR station-keeping with
along-line thrust, tidal spin pumping with the reels, a spin-limited deployment, and
spacing damping by differential reeling.

Design
------
The controller reads only the observation (decoded to SI with the scenario's scales) and
returns the env's action: N reel-rate commands and the parent thrust.

1. **Halo station-keeping: a periodic discrete-time LQR.** The formation's centre of mass
   obeys Hill's equations to O(l^2). It is therefore linearised about the periodic
   reference (:class:`~tether_gym.physics.halo.ReferenceHalo`).
   - For each control interval k of one period, the variational equations along the
     reference give the state-transition matrix Phi_k and the input matrix Gamma_k. Gamma_k
     is the response to a constant acceleration held over the interval, the env's
     zero-order hold.
   - The periodic Riccati recursion, iterated over periods until it converges, gives the
     phase-indexed gains K_k.
   - The command is u = -K_k dx, where dx is the deviation of the centre of mass: the
     parent's observed deviation plus its offset sum mu_i l_i u_i.
   - At the L2 point the same holds, with the constant Jacobian and the discrete algebraic
     Riccati equation.
   - Weights (Bryson's rule): 1/(``position_scale_km``)^2, 1/(``velocity_scale_m_s``)^2 and
     1/(``thrust_share`` F_max/m)^2.

   The thrust is fired **only along the tether line** (N = 2, ``line_thrust``), because the
   formation is extremely soft to a parent acceleration a across it:
   theta_i'' = -a.e_theta,i / l_i. For a collinear pair e_theta,2 = -e_theta,1, so a thrust
   across the line turns the two tethers oppositely. At 1e-7 N and 200 m, with a = F/m_P on
   the 100 kg parent (the tension, along the line, does not resist it), this turns each
   tether by about 2.2 n per day (the pair's spacing by twice that;
   ``tests/physics/test_eom.py``), and a z thrust tilts both tethers out of plane.
   Along the line the thrust only changes the tensions, by mu_i F. The line turns with the
   spin, so the thrust averages to about half the commanded one.
   Every thrust is capped so that no tension falls by more than ``tension_share``.
2. **Spin: pumped from the tidal field with the reels.** Per unit mass, a tether's angular
   momentum h = l^2 (theta' + 1) obeys dh/dtau = -6 l^2 sin(2 theta) in Hill's field
   (U_xx - U_yy = 12).
   - At constant length this averages to zero. With l = l_s (1 - e sin 2 theta) it grows,
     averaged over time, by 6 e l_s^2 (2 Omega - 1)/(Omega - 1) per tau (Omega = theta' + 1;
     the tether lingers in the long half of the cycle), times the halo's tidal factor
     (U_xx - U_yy)/12 = 0.836 on average: 1.67-1.78 x 6 e l_s^2 for Omega >= 9
     (``tether_gym.physics.pumping``, docs/physics.md).
   - When the mean spin is below ``target_spin_nmean``, the depth is e = ``pump_depth`` x
     clip(``spin_gain`` (Omega* - Omega)/Omega*, 0, 1). The modulation is predicted over the
     interval at the current spin.
   - The two tethers of a pair share sin 2 theta, so they stay collinear.
   - The modulation fades out before the end (``closeout_days``, ``settle_days``).
3. **Deployment limited by the spin** (``spin_limited_deployment``). Reeling leaves h
   unchanged, so reeling out from l0 to l divides theta' + 1 by (l/l0)^2. That is why the
   paper's law loses the spin.
   - The controller reels out only as far as keeps theta' + 1 >= ``spin_margin_nmean`` + 1:
     l <= sqrt(h_bar / (margin + 1)), where h_bar is h with its tidal oscillation
     3 l^2 cos(2 theta)/theta' removed.
   - The pumping then raises h, so the allowed length grows.
   - Over the last ``closeout_days`` the aim blends into the targets, reaching them
     ``settle_days`` before the end.
   - Retrieval and station-keeping follow the schedule instead.
4. **Reels: tracked, braked, and never accelerated outward faster than the tension allows.**
   - The command is the aim's rate at the end of the interval plus an approach term toward
     the aim: ``length_gain`` (l_aim - l)/dt, but never faster than sqrt(2 a |l_aim - l|)
     with a = ``braking_share`` x the reel's maximum acceleration: the speed from which the
     reel can still stop in the distance left.
     A reel at 1e-4 m/s needs 5.8 days and 25 m to stop at 2e-10 m/s^2. Without this
     braking curve the closing run overshot 500 m by 20 m and came back 35 m short.
   - Its outward acceleration stays below ``tension_share`` of the worst-orientation tension
     per unit mass, l n^2 ((theta'+1)^2 - 4). A reel accelerating outward at l'' unloads its
     tether by m l''.
   - A static formation (``task.target_spin_nmean`` = 0, ``formation.spin_nmean`` = 0 and no
     ``randomization.spin_range_nmean``) uses the observed tension instead: the
     bound above is zero below 1 n, and a tether that hardly turns keeps its tension over
     an interval. (With the bound, the controller never reeled out on
     L2StaticReconfiguration.) On v0 the 50 km turnaround at 51.8 days stayed out of reach
     (the tension-limited reel got to about 25 km). On v1 the env's tension governor flies
     the payout at the tidal tension itself (l'' up to 9 n^2 l, a cosh(3 n t) growth), so the
     controller no longer caps it: it reaches 50 km in about 46 days, brakes the payout at
     the reel's inward limit, and succeeds on every validation seed.
   - With ``actuators.spin_pump`` (HaloDeployment v2) the env pumps, damps and bounds the
     reels itself with these same laws (``core._pump_terms``), and the controller sets only
     the mean length: it asks for the target L + r T whose servo rate r is its law for the
     mean (items 3 and 4), with L the mean the env's modulation is about.
5. **Spacing: damped by differential reeling** (N = 2, ``spacing_gain``). The spacing error
   delta = theta_2 - theta_1 - pi of the pair is a bending mode of the free-hub chain, and
   at the low spins of the deployment (2-5 n) the tidal gradient (-12 cos(2 theta) delta)
   and the 2 theta pumping drive it parametrically. Reeling turns a tether through the
   Coriolis term, theta_i'' = -2 (l_i'/l_i)(theta_i' + 1) + ..., so
   delta'' = -2 (theta' + 1)(l_2' - l_1')/l. The controller adds
   l_2' - l_1' = c delta' l / (2 (theta' + 1)), which asks for delta'' = -c delta' with
   c = ``spacing_gain`` per tau. It fades out with the pumping before the end, so the
   lengths settle on the targets. Its authority is ample: 1e-5 m/s of differential rate at
   300 m and 4 n gives about 2 n^2, and it needs only about 2e-11 m/s^2 of the reels.

What was tried and dropped:

- **The physics notes' thrust torque about the centre of mass** (unequal lengths put the
  parent off the centre of mass, and it thrusts along z x d; removed from the code). It adds
  angular momentum d x F, but for the reason above it scissors the pair: the spacing error
  passed 100 deg within 180 days on HaloDeployment.
- **Differential pumping to hold the spacing** (a differential sin 2 theta modulation;
  removed). Both signs destabilised the pair in a 6-seed trial. The rate damper of item 5
  replaced it.
- **An LQR with in-plane inputs only** for the along-line thrust (and the line command
  doubled, since a rotating line passes half of it on average). It did not help
  HaloStationkeeping (16 % and 24 % against 32 % on seeds 100-149; see below).

Tuning was done on HaloDeployment, on seeds 100-199 (the evaluation seeds start at 10,000).
Each row changes one value from the defaults.

| change from the defaults | success (of 100) | what fails |
|---|---|---|
| none (the defaults) | 100 | |
| spacing_gain 0 (no damper) | 51 | spacing, spin, final length |
| spacing_gain 2 | 67 | spin |
| spacing_gain 8 | 100 | |
| braking_share 0 (no braking) | 75 | final length, spacing |
| braking_share 0.25 / 0.35 | 100 / 97 | spin |
| pump_depth 0.12 / 0.14 | 0 / 71 | spin at the end (and final length at 0.12) |
| pump_depth 0.16 / 0.18 | 82 / 46 | slack |
| spin_margin_nmean 3 / 4 | 100 / 100 | |
| spin_margin_nmean 4.5 | 65 | spin at the end |

The defaults also succeed on all of seeds 200-299 and 300-399. The binding constraint is
the spin at the end: about 1.9 n (1.1 n at the least over seeds 100-399) against the 1 n
floor. Pumping is
what limits it. Too shallow and the angular momentum falls short; too deep and the reels
slacken the tethers at 2-4 n, where the smallest tensions are 1e-10 to 1e-9 N.

Success here is the env's ``info["is_success"]`` (the scenario's ``success`` section): the
final lengths within 2 % of 500 m, the tethers taut throughout, the spin at the end >= 1 n,
|phi - 90| and the spacing error <= 20 deg, and the parent within 1000 km of the halo. The
paper's law fails on every seed (on v0, slack on 84 of them; on v1 the tension governor
keeps it taut and it loses the spin). The tuning table above was measured on v0; on v1 the
defaults succeed on every validation and held-out seed (README panel).

The controller is sensitive to noise on the reels. Gaussian noise of std 0.01 on the reel
actions (1e-6 m/s, an acceleration of 1.2e-11 m/s^2 over the day) cut the success from 100 to
12 of 100 on the tuning seeds; std 0.003 on every action kept 98. This is why the residual
agents explore with a tiny std (``configs/train/ppo.yaml``).

**Where it falls short: HaloStationkeeping** (injection errors of 1 km and 0.1 mm/s per
axis). The parent goes more than 1000 km from the halo on 53 of the 100 held-out seeds
(10000-10099; 34 of seeds 100-149). The LQR weights do not change this (thrust_share
0.1-0.5, position scale 1-3 km, velocity scale 0.1-0.3 mm/s: 20 to 23 of seeds 100-129
leave the halo in every case). The cause is authority:

- At 1 km the LQR asks for about 2e-7 N, more than F_max = 1e-7 N, so the thrust saturates.
  Saturated along a rotating line, it gives on average (2/pi) F_max in the direction asked
  for.
- The halo's unstable mode grows by e every 24 days (monodromy eigenvalue 1502 over 178.9
  days: lambda = 0.041/day). A saturated acceleration a catches at most about a/lambda^2
  along that mode: 0.95 km at (2/pi) F_max/m, against 1.5 km at F_max/m.
- Thrust in any direction keeps the halo on all of seeds 100-129 (median largest deviation
  1.1 km) but scissors the pair (slack on 19 of them). Thrust in the plane of the pair is enough;
  the z component is not needed.

The defaults are pump_depth 0.15, spin_margin_nmean 3.5 (3 when the env pumps), tension_share
0.6, spacing_gain 4 and braking_share 0.3. When the env pumps (``actuators.spin_pump``) its own
``spin_pump_*`` settings replace spin_gain, pump_depth, spacing_gain, the reel tension_share and
symmetric_reel, which the controller then does not use. LQR: 1 km, 0.1 mm/s, and half the
maximum acceleration.
"""

from __future__ import annotations

import math

import numpy as np

from tether_gym.agents.base import observation_decoder
from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig
from tether_gym.physics import units
from tether_gym.physics.stationkeeping import periodic_lqr_gains


class ClassicalController:
    """Periodic-LQR station-keeping, tidal spin pumping, spin-limited deployment, spacing
    damping and reel braking (see the module docstring).

    Args:
        cfg: the scenario (``env.unwrapped.config``).
        position_scale_km: [km] Bryson scale of the halo position error.
        velocity_scale_m_s: [m/s] Bryson scale of the halo velocity error.
        thrust_share: Bryson scale of the LQR acceleration, as a fraction of F_max/m.
        spin_gain: pumping depth fraction per relative spin shortfall.
        tension_share: no thrust or outward reel acceleration may take more than this share
            of a tension.
        length_gain: proportional length correction per interval.
        pump_depth: relative length modulation e at full spin shortfall.
        closeout_days: [days] before the horizon, the aim blends into the targets and the
            modulation fades.
        settle_days: [days] the targets are held this long before the horizon.
        line_thrust: fire the station-keeping thrust along the tether line only (N = 2).
        spin_limited_deployment: when the schedule reels out, reel out only as fast as the
            spin margin allows.
        spin_margin_nmean: [n] the spin the deployment keeps (None: 3.5, or 3 when the env
            pumps, ``actuators.spin_pump``).
        spacing_gain: [1/tau] damping rate c asked of the spacing error by differential
            reeling (N = 2; 0 turns it off).
        braking_share: share of the reel's maximum acceleration its braking curve toward the
            aim assumes (0 turns the curve off).
        thrust_lead: fire along the tether line as it will be this fraction through the
            interval (the line turns while the thrust is held; 0: the line at the start).
            With 0.5 the station-keeping's spacing failures vanish (worst spacing 28.6 deg ->
            11.3 deg on HaloStationkeeping's validation seeds).
        line_turn_max_rad: [rad] along-line firing (and its lead) only while the line turns
            less than this over an interval; faster, the held thrust averages out across the
            line and is fired as the LQR asks.
        symmetric_reel: never ramp a reel inward faster than ``max_reel_accel_m_s2`` (the
            outward bound), although the hardware may (``max_reel_inward_accel_m_s2``): the
            pumping and the damper assume a symmetric ramp (with the fast inward ramp the
            deployment keeps too little spin: 20 % success on seeds 5000-5019 against 100 %).
            A static formation uses the fast inward ramp to brake its payout.
    """

    def __init__(self, cfg: ScenarioConfig, *, position_scale_km: float = 1.0,
                 velocity_scale_m_s: float = 1e-4, thrust_share: float = 0.5,
                 spin_gain: float = 2.0, tension_share: float = 0.6,
                 length_gain: float = 0.5, pump_depth: float = 0.15,
                 closeout_days: float = 45.0, settle_days: float = 12.0,
                 line_thrust: bool = True, spin_limited_deployment: bool = True,
                 spin_margin_nmean: float | None = None, spacing_gain: float = 4.0,
                 braking_share: float = 0.3, thrust_lead: float = 0.5,
                 line_turn_max_rad: float = 1.0, symmetric_reel: bool = True):
        self.cfg = cfg
        self.spin_gain = spin_gain
        self.tension_share = tension_share
        self.length_gain = length_gain
        self.pump_depth = pump_depth
        self.closeout_days = closeout_days
        self.settle_days = settle_days
        self.line_thrust = line_thrust
        # the spin margin: 3.5 n with the controller's own pumping, 3 n with the env's
        # (actuators.spin_pump; tuned on seeds 100-163: 98 % at 3, 70 % at 3.5, 59 % at 3.25)
        if spin_margin_nmean is None:
            spin_margin_nmean = 3.0 if cfg.actuators.spin_pump else 3.5
        self.spin_margin_nmean = spin_margin_nmean
        self.spacing_gain = spacing_gain
        self.braking_share = braking_share
        self.symmetric_reel = symmetric_reel
        self.thrust_lead = thrust_lead
        self.line_turn_max_rad = line_turn_max_rad
        act = cfg.actuators
        a_in = (act.max_reel_accel_m_s2 if act.max_reel_inward_accel_m_s2 is None
                else act.max_reel_inward_accel_m_s2)
        self.governed = bool(act.reel_governor)
        self.a_max = cfg.actuators.max_reel_accel_m_s2
        ep = core.env_params(cfg)
        self.n = cfg.n_tethers
        self.dt_days = cfg.task.control_interval_days
        self.dt_tau = ep.dt
        self.horizon_days = cfg.task.horizon_days
        self.mu = ep.nominal_mass_ratios
        self.total_mass = ep.total_mass_kg
        self.f_max = cfg.actuators.max_thrust_newton
        self.v_max = cfg.actuators.max_reel_rate_m_s
        self._decoder = observation_decoder(cfg)
        self.env_holds_halo = act.thrust_command == "hold"
        # actuators.spin_pump: the env pumps, damps and bounds the reels itself; the
        # controller then sets only the mean length, through the env's servo
        self.env_pumps = bool(act.spin_pump)
        self.target_spin = cfg.task.target_spin_nmean
        # a static formation: no spin asked, none given, none drawn
        self.static = (self.target_spin <= 0.0 and cfg.formation.spin_nmean == 0.0
                       and cfg.randomization.spin_range_nmean is None)
        # a static formation brakes a payout with the reel's (fast) inward limit
        self.a_brake_payout = a_in if (self.static or not symmetric_reel) else self.a_max
        self.has_phase = ep.reference.has_phase
        wl = ep.task.wl
        self.l_final_m = units.nd_to_m(wl[-1])
        self.deploying = (spin_limited_deployment and self.target_spin > 0
                          and bool(np.any(wl[-1] > wl[0])))
        acc_max = units.m_s2_to_nd(self.f_max / self.total_mass) if self.f_max > 0 else 1.0
        r_acc = 1.0 / (thrust_share * acc_max) ** 2
        q_pos = 1.0 / units.km_to_nd(position_scale_km) ** 2
        q_vel = 1.0 / units.m_s_to_nd(velocity_scale_m_s) ** 2
        self.gains, self.bin_tau = periodic_lqr_gains(core.reference_key(cfg, ep.reference),
                                                      ep.dt, q_pos, q_vel, r_acc)

    # ------------------------------------------------------------------------------------
    def _act(self, o: np.ndarray) -> np.ndarray:
        """Actions (B, N+3) for observations (B, D)."""
        n = self.n
        nb = o.shape[0]
        d = self._decoder.decode(o)
        t_days = d.time_days.astype(np.float64)
        theta, phi = d.theta_rad, d.phi_rad
        thd, phd = d.theta_dot_nmean, d.phi_dot_nmean
        length_m = d.tether_length_m
        rate_m_s = d.length_rate_m_s
        tension_newton = d.tension_per_mass_m_s2 * self.mu * self.total_mass
        sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
        u = np.stack([ct * sp, st * sp, cp], axis=-1)  # (B, N, 3)
        ud = (thd[..., None] * np.stack([-st * sp, ct * sp, np.zeros_like(sp)], axis=-1)
              + phd[..., None] * np.stack([ct * cp, st * cp, -sp], axis=-1))
        # centre of mass relative to the parent [m], [m/s]
        w = self.mu[None, :, None]
        com_m = (w * length_m[..., None] * u).sum(axis=1)
        com_v = (w * (length_m[..., None] * ud * units.N_RAD_S
                      + rate_m_s[..., None] * u)).sum(axis=1)
        dx = np.concatenate([units.km_to_nd(d.halo_position_km + com_m / 1000.0),
                             units.m_s_to_nd(d.halo_velocity_m_s + com_v)], axis=1)
        # 1. station-keeping: the phase-indexed LQR gain, u = -K dx
        m = self.gains.shape[0]
        if self.has_phase:
            phase = np.mod(d.phase_rad / (2 * math.pi), 1.0)
            k = (phase * m).astype(np.int64) % m
        else:
            k = np.zeros(nb, dtype=np.int64)
        acc_nd = -np.einsum("bij,bj->bi", self.gains[k], dx)
        force = units.nd_to_m_s2(acc_nd) * self.total_mass  # [N]
        # the line turns by turn = theta' dt over an interval; beyond line_turn_max_rad the
        # held thrust sweeps across the turning line and averages out across it (no net
        # scissoring), so it is fired as the LQR asks (at 3000 n the line turns 8 times a day)
        slow_line = np.abs(thd.mean(axis=1)) * self.dt_tau <= self.line_turn_max_rad
        if self.line_thrust and n == 2:
            # fire only along the tether line: a parent acceleration across the line turns
            # the two tethers oppositely (theta_i'' = -a.e_theta,i / l_i: it scissors the
            # pair at ~2.2 n per day for 1e-7 N), and one along z tilts both out of plane
            line = u[:, 0] - u[:, 1]
            line /= np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
            along = (force * line).sum(axis=1, keepdims=True) * line
            force = np.where(slow_line[:, None], along, force)
        # cap: thrust F changes tether i's tension by -mu_i F.u_i (the subsatellite must be
        # pulled along); no tension may drop by more than tension_share, |F| <= F_max
        toward = np.einsum("bni,bi->bn", u, force) * self.mu
        with np.errstate(divide="ignore", invalid="ignore"):
            limits = np.where(toward > 0, self.tension_share * tension_newton / toward, np.inf)
        norm = np.maximum(np.linalg.norm(force, axis=1), 1e-300)
        scale = np.minimum(np.minimum(1.0, limits.min(axis=1)), self.f_max / norm)
        scale = np.where(np.all(tension_newton > 0, axis=1), scale, 0.0)
        force = force * scale[:, None]
        if self.line_thrust and n == 2 and self.thrust_lead > 0:
            # the thrust is held for the whole interval while the line turns (about 10 deg a
            # day at 10 n): aim it at the line as it will be thrust_lead x through the
            # interval, or the growing cross-line part scissors the pair
            beta = np.where(slow_line, self.thrust_lead * thd.mean(axis=1) * self.dt_tau, 0.0)
            cb, sb = np.cos(beta), np.sin(beta)
            force = np.stack([cb * force[:, 0] - sb * force[:, 1],
                              sb * force[:, 0] + cb * force[:, 1], force[:, 2]], axis=1)
        # 2. spin by tidal pumping: l = l_aim (1 - e sin 2 theta) gains ~1.7 x 6 e n per tau
        spin = thd.mean(axis=1)
        need = np.zeros(nb)
        if self.env_pumps:
            # the env's modulation (core._pump_terms), to read the mean length off l
            act = self.cfg.actuators
            spin_gain, pump_depth = 2.0, act.spin_pump_depth
            closeout, settle = act.spin_pump_closeout_days, act.spin_pump_settle_days
        else:
            spin_gain, pump_depth = self.spin_gain, self.pump_depth
            closeout, settle = self.closeout_days, self.settle_days
        if self.target_spin > 0:
            need = np.clip(spin_gain * (self.target_spin - spin) / self.target_spin, 0.0, 1.0)
        window = max(closeout - settle, 1e-9)
        fade = np.clip((self.horizon_days - settle - t_days) / window, 0.0, 1.0)
        depth = (pump_depth * need * fade)[:, None]
        # the closing run blends the aim into the targets over the controller's own window
        window = max(self.closeout_days - self.settle_days, 1e-9)
        turn_rate = thd * units.days_to_tau(1.0)  # rad per day

        def modulation(dt_days):
            mod = np.sin(2.0 * (theta + turn_rate * dt_days))
            if n == 2:  # a collinear pair (theta, theta + pi) shares sin 2 theta
                mod = np.repeat(mod.mean(axis=1, keepdims=True), 2, axis=1)
            return depth * mod

        # 3. the lengths aimed at
        if self.deploying:
            # spin-limited deployment: per unit mass h = l^2 (theta' + 1) is unchanged by
            # reeling, so reel out only as far as keeps theta' + 1 >= spin_margin_nmean + 1, i.e.
            # l <= sqrt(h / (margin + 1)), and let the pumping raise h; the tidal torque makes
            # h oscillate at 2 theta by 3 l^2 cos(2 theta)/theta', removed here
            h_bar = length_m**2 * (thd + 1.0 - 3.0 * np.cos(2.0 * theta)
                                   / np.maximum(thd, 1.0))
            allowed = np.sqrt(np.maximum(h_bar.mean(axis=1), 0.0) / (self.spin_margin_nmean + 1.0))
            base = np.minimum(allowed, float(self.l_final_m.max()))
            # below the margin: hold, do not reel out
            base = np.where(thd.min(axis=1) < self.spin_margin_nmean,
                            np.minimum(base, length_m.mean(axis=1)), base)
            # the closing run: over the last closeout_days the aim blends into the targets,
            # reaching them settle_days before the end
            blend = np.clip((self.horizon_days - t_days - self.settle_days) / window, 0.0,
                            1.0)[:, None]
            base = blend * base[:, None] + (1.0 - blend) * self.l_final_m[None, :]

            def aim(dt_days):
                return base * (1.0 - modulation(dt_days))
        else:
            def aim(dt_days):
                sched, _ = self._decoder.schedule_m(d.steps + dt_days / self.dt_days)
                return sched * (1.0 - modulation(dt_days))

        dt = self.dt_days
        dt_s = dt * 86400.0
        if self.env_pumps:
            return self._mean_length_action(d, length_m, modulation(0.0),
                                            base if self.deploying else None)
        rate_end = (aim(1.5 * dt) - aim(0.5 * dt)) / dt_s
        err = aim(0.0) - length_m
        approach = self.length_gain * err / dt_s
        if self.braking_share > 0:
            # never approach the aim faster than the reel can stop in the distance left:
            # |l' - l_aim'| <= sqrt(2 a |err|), a = braking_share x the reel's acceleration
            # (a payout is braked by an inward acceleration, a reel-in by an outward one)
            a_brake = self.braking_share * np.where(err > 0, self.a_brake_payout, self.a_max)
            approach = np.sign(err) * np.minimum(np.abs(approach),
                                                 np.sqrt(2.0 * a_brake * np.abs(err)))
        rate_cmd = rate_end + approach
        if self.spacing_gain > 0 and n == 2:
            # damp the spacing mode delta = theta_2 - theta_1 - pi by the Coriolis term of
            # differential reeling: theta_i'' = -2 (l_i'/l_i)(theta_i' + 1) + ..., so
            # delta'' = -2 (theta' + 1)(l_2' - l_1')/l; ask for delta'' = -c delta'
            ddot = (thd[:, 1] - thd[:, 0]) * units.N_RAD_S  # delta' [rad/s]
            w = spin + 1.0  # inertial spin [n]; keep its sign (retrograde)
            wbar = np.where(np.abs(w) < 1.0, np.where(w < 0.0, -1.0, 1.0), w)
            diff = self.spacing_gain * fade * ddot * length_m.mean(axis=1) / (2.0 * wbar)
            rate_cmd = rate_cmd + 0.5 * diff[:, None] * np.array([-1.0, 1.0])
        # a reel accelerating outward at l'' unloads its tether by m l'': keep l'' below
        # tension_share x the worst-orientation tension per unit mass, l n^2 ((theta'+1)^2 - 4)
        hold = self.tension_share * length_m * units.N_RAD_S**2 \
            * np.maximum((thd + 1.0) ** 2 - 4.0, 0.0)
        if self.static:
            # a static formation (no spin asked): the worst-orientation bound is zero below
            # 1 n, but the orientation hardly changes over an interval, so the tension now
            # bounds it (it already carries the present reel acceleration); with the env's
            # tension governor on, the governor bounds it (it flies each interval at the
            # largest outward acceleration that keeps the tension margin)
            if self.governed:
                hold = np.full_like(length_m, np.inf)
            else:
                hold = self.tension_share * np.maximum(d.tension_per_mass_m_s2, 0.0)
        rate_cmd = np.minimum(rate_cmd, rate_m_s + hold.min(axis=1, keepdims=True) * dt_s)
        if self.symmetric_reel and not self.static:
            # the pumping and the damper are designed for a reel that ramps as fast inward as
            # outward: do not use the faster inward limit of the hardware
            rate_cmd = np.maximum(rate_cmd, rate_m_s - self.a_max * dt_s)
        action = np.empty((nb, n + 3))
        # with target reels the servo runs at (target - l)/T: the rate command is the target
        # l + rate x T, as an action (core.reel_actions)
        action[:, :n] = core.reel_actions(self.cfg, rate_cmd, length_m, t_days)
        if self.env_holds_halo:
            # actuators.thrust_command 'hold': the env flies these same gains itself, so the
            # controller adds no correction
            action[:, n:] = 0.0
        else:
            action[:, n:] = force / self.f_max if self.f_max > 0 else 0.0
        return np.clip(action, -1.0, 1.0)

    def _mean_length_action(self, d, length_m, m0, base):
        """Actions with ``actuators.spin_pump``: the env modulates the length about a mean L
        = l/(1 - m0) and approaches the action's target with it through its servo, so the
        controller asks for the target L + r T whose servo rate r is its own law for the
        mean: the aim's rate plus ``length_gain`` x the error per interval, within the
        braking curve (the aim: ``base``, the spin-limited length, or the schedule)."""
        dt_s = self.dt_days * units.SECONDS_PER_DAY
        mean = length_m / (1.0 - m0)
        if base is None:
            sched = [self._decoder.schedule_m(d.steps + k)[0] for k in (0.0, 0.5, 1.5)]
            aim, rate_aim = sched[0], (sched[2] - sched[1]) / dt_s
        else:
            aim, rate_aim = base * np.ones_like(length_m), 0.0
        err = aim - mean
        approach = self.length_gain * err / dt_s
        if self.braking_share > 0:
            a_brake = self.braking_share * np.where(err > 0, self.a_brake_payout, self.a_max)
            approach = np.sign(err) * np.minimum(np.abs(approach),
                                                 np.sqrt(2.0 * a_brake * np.abs(err)))
        target = mean + (rate_aim + approach) * self.cfg.actuators.reel_target_time_days \
            * units.SECONDS_PER_DAY
        nb = length_m.shape[0]
        action = np.zeros((nb, self.n + 3))
        action[:, :self.n] = self.cfg.actuators.action_of_target(
            np.maximum(target, self.cfg.actuators.min_tether_length_m),
            core.scheduled_length_m(self.cfg, d.time_days.astype(np.float64)
                                    + self.cfg.task.control_interval_days))
        return np.clip(action, -1.0, 1.0)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """SB3's signature: actions for an observation (D,) or a batch (B, D)."""
        o = np.asarray(obs)
        if o.ndim == 1:
            return self._act(o[None])[0].astype(np.float32), state
        return self._act(o).astype(np.float32), state
