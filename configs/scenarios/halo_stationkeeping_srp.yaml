# HaloStationkeeping with solar radiation pressure (issue 14; not in the paper): every body
# 1 m^2 per 100 kg at C_r 1.3 (5.8e-8 m/s^2, 174x the thrust), each body's area drawn within
# +-0.1 % per episode.  Only the differential part acts (srp_include_mean: false): the
# formation's mean would need an SRP-displaced reference halo.  The spread is what the
# 200 m, 10 n formation tolerates: with the classical controller 95 % of 20 held-out episodes
# succeed at +-0.1 %, 65 % at +-0.2 % and 5 % at +-1 % (spacing lost, tethers slack); a 1 %
# difference needs ~7.5 n at 200 m just to stay taut, 10 % needs 26 n
# (python -m tether_gym.reproduce --sections srp).
# Registered as TetherGym/HaloStationkeepingSRP-v1; train with
# python train.py --scenario HaloStationkeepingSRP
name: halo_stationkeeping_srp
description: HaloStationkeeping under a differential solar radiation pressure (+-0.1 % area-to-mass)
formation:
  parent_mass_kg: 100.0
  sub_masses_kg: [100.0, 100.0]
  tether_length_m: 200.0
  theta_deg: [0.0, 180.0]
  phi_deg: [85.0, 95.0]
  spin_nmean: 10.0
orbit:
  reference: genesis_south
  start_phase: 0.0
task:
  length_schedule: [[0.0, 200.0]]
  interpolation: linear
  horizon_days: 360.0          # two periods of 178.86 days
  control_interval_days: 1.0
  target_spin_nmean: 10.0
actuators:
  max_reel_rate_m_s: 1.0e-4
  max_reel_accel_m_s2: 2.0e-10   # outward: T = m (l w^2 - l''): faster than ~1e-9 m/s^2 slackens the tether
  max_reel_inward_accel_m_s2: 1.0e-6   # reeling in or braking a payout raises the tension: the reel's own limit
  reel_governor: true
  governor_min_tension_newton: 1.0e-11   # the governor keeps every tension above this
  governor_max_length_ratio: 1.5   # and the lengths within 1.5x of each other: unequal tethers swing the parent and slacken the short one (docs/environments.md)
  min_tether_length_m: 150.0
  max_tether_length_m: 250.0
  max_thrust_newton: 1.0e-7
reward:
  length_scale_m: 5.0         # about the success tolerance (2 % of 200 m = 4 m)
  halo_scale_km: 100.0
termination:
  slack_tension_newton: 0.0
  min_separation_m: 5.0
  max_halo_deviation_km: 10000.0
randomization:
  # per axis.  Feasible by construction: the largest error along the halo's unstable mode
  # this box can make is 0.417 km (x-equivalent), against 0.626 km that 1e-7 N fired along
  # the turning tether line can still catch (0.916 km in the best direction); v0's
  # +-1 km / +-1e-4 m/s reached 1.391 km, beyond any policy on 10 % of the box
  # (docs/environments.md, "Why each task can be won").
  injection_position_km: 0.3
  injection_velocity_m_s: 3.0e-5
  theta_noise_deg: 5.0
  phi_noise_deg: 2.0
  theta_rate_noise_nmean: 0.5
  phi_rate_noise_nmean: 0.2
  spin_range_nmean: [9.0, 11.0]
  mass_ratio_range: null
  srp_area_spread: 0.001
srp:
  srp_enabled: true
  srp_include_mean: false
  parent_area_m2: 1.0
  sub_areas_m2: 1.0
  parent_reflectivity: 1.3
  sub_reflectivity: 1.3
physics:
  # an interval needs ~300 integrator steps at the retrieval's 4000 n; a pathological one fails
  # fast (numerical_failure) instead of costing seconds (the default allows 2,000,000)
  max_steps_per_interval: 20000
