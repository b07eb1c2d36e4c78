# Exponential retrieval 500 m -> 50 m on the southern Genesis halo at 30 n (paper Sec. IV.C,
# Fig. 12): Eq. 27 with lambda_e = -0.3 (446.18 days).  Angular momentum spins the formation
# up to about 3000 n; the paper's law keeps the plane within +-6 deg.
name: halo_retrieval
description: retrieve 500 m -> 50 m on the schedule of Eq. 27, keeping plane and spacing
formation:
  parent_mass_kg: 100.0
  sub_masses_kg: [100.0, 100.0]
  tether_length_m: 500.0
  theta_deg: [0.0, 180.0]
  phi_deg: [85.0, 95.0]
  spin_nmean: 30.0
orbit:
  reference: genesis_south
task:
  length_schedule: [[0.0, 500.0], [446.18, 50.0]]
  interpolation: exponential
  horizon_days: 460.0
  control_interval_days: 1.0
  target_spin_nmean: 30.0          # a floor: retrieval spins up by itself
actuators:
  max_reel_rate_m_s: 1.0e-4
  max_reel_accel_m_s2: 2.0e-9    # outward: 10 % of the 1.9e-8 m/s^2 centripetal acceleration at 500 m, 31 n
  max_reel_inward_accel_m_s2: 1.0e-6   # reeling in or braking a payout raises the tension: the reel's own limit
  reel_governor: true
  governor_min_tension_newton: 1.0e-11   # the governor keeps every tension above this
  governor_max_length_ratio: 1.5   # and the lengths within 1.5x of each other: unequal tethers swing the parent and slacken the short one (docs/environments.md)
  min_tether_length_m: 45.0    # bounds the spin (h = l^2 (theta'+1) is kept): <= 32 n x (500/45)^2 ~ 4000 n, so no step costs more than ~2x the paper's 3000 n
  max_tether_length_m: 600.0
  max_thrust_newton: 1.0e-7
reward:
  # about the success tolerance (1 m at the 50 m target): the length terms must tell 1 m from
  # 5 m, which a 50 m scale did not (from-scratch PPO stopped at the 45 m floor); far from the
  # schedule the potential's part linear over the whole leg draws the tether back
  length_scale_m: 5.0
termination:
  min_separation_m: 5.0
  max_halo_deviation_km: 10000.0
randomization:
  theta_noise_deg: 5.0
  phi_noise_deg: 2.0
  theta_rate_noise_nmean: 0.5
  phi_rate_noise_nmean: 0.2
  spin_range_nmean: [28.0, 32.0]
physics:
  # an interval needs ~300 integrator steps at the retrieval's 4000 n; a pathological one fails
  # fast (numerical_failure) instead of costing seconds (the default allows 2,000,000)
  max_steps_per_interval: 20000
