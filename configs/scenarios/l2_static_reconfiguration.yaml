# Static (non-spinning) formation at its equilibrium near L2 (paper Sec. III, Figs. 4-6):
# mu_i = 1/3, tethers along the x axis held by the tidal field, deployed 10 km -> 50 km at the
# paper's linear rate lambda_C = 3e-5 (Eq. 26: 51.79 days) and retrieved back.  The parent sits
# at x_e (a few nanometres from L2 for these lengths); L2 itself is unstable (2.53 n).
# The tidal field holds a static tether with only T = m_i (9 n^2 l - l''), 3.6e-9 m/s^2 per kg
# at 10 km: a reel that accelerates outward faster than that slackens its tether.  So the
# reel ramps at most at 2e-9 m/s^2 and takes ~50 days to reach the paper's 8.9 mm/s: the
# paper's impulsive start (and stop) of Eq. 26 cannot be flown, and the schedule below is a
# target the agent lags behind; the horizon leaves time to finish.
name: l2_static_reconfiguration
description: deploy 10 km -> 50 km and retrieve back on the linear schedule of Eq. 26 at L2
formation:
  parent_mass_kg: 100.0
  sub_masses_kg: [100.0, 100.0]
  tether_length_m: 10000.0
  theta_deg: [5.0, 185.0]
  phi_deg: [85.0, 95.0]
  spin_nmean: 0.0
orbit:
  reference: l2_point
task:
  length_schedule: [[0.0, 10000.0], [51.79, 50000.0], [103.58, 10000.0]]
  interpolation: linear
  horizon_days: 200.0
  control_interval_days: 0.5
  target_spin_nmean: 0.0
actuators:
  max_reel_rate_m_s: 0.02      # the law reels at 3e-5 eps*ell*n = 8.9e-3 m/s
  max_reel_accel_m_s2: 2.0e-8   # outward; above the tidal tension 9 n^2 l (3.6e-9 m/s^2 at 10 km, 1.8e-8 at 50 km): the governor binds
  max_reel_inward_accel_m_s2: 1.0e-6   # reeling in or braking a payout raises the tension: the reel's own limit
  reel_governor: true
  governor_min_tension_newton: 1.0e-8   # 3 % of the 3.6e-7 N tension of the 10 km formation
  governor_reel_in_pace: 0.5   # a reel-in speeds up at most at half the tension's pace (so it can be braked), or random reels ratchet the tethers to the floor and slacken 43 % of episodes (docs/environments.md)
  min_tether_length_m: 1000.0
  max_tether_length_m: 60000.0
  max_thrust_newton: 1.0e-7
reward:
  spin_weight: 0.0
  spin_floor_weight: 0.0
  length_scale_m: 200.0       # the success tolerance (2 % of the 10 km target)
  halo_scale_km: 10.0
termination:
  min_separation_m: 1000.0
  max_halo_deviation_km: 1000.0
randomization:
  injection_position_km: 0.01
  injection_velocity_m_s: 1.0e-6
  theta_noise_deg: 2.0
  phi_noise_deg: 2.0
physics:
  # an interval needs ~300 integrator steps at the retrieval's 4000 n; a pathological one fails
  # fast (numerical_failure) instead of costing seconds (the default allows 2,000,000)
  max_steps_per_interval: 20000
