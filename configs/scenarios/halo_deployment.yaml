# Exponential deployment 50 m -> 500 m on the southern Genesis halo at 30 n (paper Sec. IV.C,
# Fig. 11).  The schedule is the paper's law, Eq. 27 with lambda_e = 0.3: ln(10)/0.3 tau =
# 446.18 days.  Reeling out alone conserves angular momentum, so the spin falls as 1/l^2 and
# crosses zero (297 days with the paper's law, then slack at 424 days): keeping the spin needs
# angular momentum, which the reels can pump from the tidal field (agents/classical.py).
name: halo_deployment
description: deploy 50 m -> 500 m on the schedule of Eq. 27 while keeping spin and plane
formation:
  parent_mass_kg: 100.0
  sub_masses_kg: [100.0, 100.0]
  tether_length_m: 50.0
  theta_deg: [0.0, 180.0]
  phi_deg: [85.0, 95.0]
  spin_nmean: 30.0
orbit:
  reference: genesis_south
task:
  length_schedule: [[0.0, 50.0], [446.18, 500.0]]
  interpolation: exponential
  horizon_days: 460.0
  control_interval_days: 1.0
  target_spin_nmean: 10.0          # the mission needs some spin at 500 m, not the initial 30 n
actuators:
  max_reel_rate_m_s: 1.0e-4    # the law needs up to 3.0e-5 m/s at 500 m
  max_reel_accel_m_s2: 2.0e-10   # outward: T = m (l w^2 - l''): faster than ~1e-9 m/s^2 slackens the tether
  max_reel_inward_accel_m_s2: 1.0e-6   # reeling in or braking a payout raises the tension: the reel's own limit
  reel_governor: true
  governor_min_tension_newton: 1.0e-11   # the governor keeps every tension above this
  governor_max_length_ratio: 1.5   # and the lengths within 1.5x of each other: unequal tethers swing the parent and slacken the short one (docs/environments.md)
  min_tether_length_m: 10.0
  max_tether_length_m: 600.0
  max_thrust_newton: 1.0e-7
reward:
  length_scale_m: 10.0        # about the success tolerance (2 % of the 500 m target)
  spin_floor_nmean: 2.0
termination:
  min_separation_m: 5.0
  max_halo_deviation_km: 10000.0
randomization:
  injection_position_km: 0.0   # as in the paper: no injection error
  injection_velocity_m_s: 0.0
  theta_noise_deg: 5.0
  phi_noise_deg: 2.0
  theta_rate_noise_nmean: 0.5
  phi_rate_noise_nmean: 0.2
  spin_range_nmean: [28.0, 32.0]
physics:
  # an interval needs ~300 integrator steps at the retrieval's 4000 n; a pathological one fails
  # fast (numerical_failure) instead of costing seconds (the default allows 2,000,000)
  max_steps_per_interval: 20000
