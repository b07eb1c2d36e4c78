train:
  algo: ppo
  scenario: TetherGymPreview/HaloReconfigurationFlat-v1
  seed: 0
  config_file: configs/train/ppo_v2.yaml
  total_timesteps: 4000000
  n_envs: 16
  policy: MlpPolicy
  norm_obs: false
  norm_reward: true
  clip_obs: 10.0
  checkpoint_freq: 500000
  keep_checkpoints: 3
  checkpoint_replay_buffer: false
  n_eval_episodes: 100
  eval_seed: 10000
  val_freq: 250000
  val_episodes: 32
  val_seed: 5000
  save_best: true
  residual: none
  residual_scale: 0.25
  device: cpu
  env_overrides:
    goal_reached_budget: 8.0
    goal_potential_budget: 2.0
  train_reward: {}
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  clip_range_vf: null
  normalize_advantage: true
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: false
  sde_sample_freq: -1
  target_kl: null
  stats_window_size: 100
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
scenario:
  name: halo_reconfiguration_flat
  description: goal-conditioned reconfiguration on the halo, flat observation
  formation:
    parent_mass_kg: 100.0
    sub_masses_kg:
    - 100.0
    - 100.0
    tether_length_m: 100.0
    theta_deg:
    - 0.0
    - 180.0
    phi_deg:
    - 85.0
    - 95.0
    spin_nmean: 30.0
    phi_rate_nmean: 0.0
  orbit:
    reference: genesis_south
    family: southern
    az_km: 400000.0
    start_phase: 0.0
  task:
    length_schedule:
    - - 0.0
      - 100.0
    interpolation: linear
    horizon_days: 400.0
    control_interval_days: 1.0
    target_spin_nmean: 0.0
  actuators:
    max_reel_rate_m_s: 0.0001
    max_reel_accel_m_s2: 2.0e-10
    max_reel_inward_accel_m_s2: 1.0e-06
    reel_governor: true
    governor_min_tension_newton: 1.0e-11
    governor_max_length_ratio: 1.5
    governor_reel_in_pace: 0.5
    governor_payout_pace: null
    min_tether_length_m: 10.0
    max_tether_length_m: 600.0
    max_thrust_newton: 1.0e-07
    reel_command: schedule
    reel_target_range_m: null
    reel_target_scale: log
    reel_target_span: 10.5
    reel_target_time_days: 15.0
    thrust_frame: tether_line
    thrust_command: hold
    thrust_residual_share: 0.0
    governor_spacing_gain: 0.0
    spin_pump: true
    spin_pump_command: action
    spin_pump_depth: 0.15
    spin_pump_spacing_gain: 1.0
    spin_pump_tension_share: 0.6
    spin_pump_closeout_days: 45.0
    spin_pump_settle_days: 12.0
  reward:
    success_bonus: 0.0
    quality_budget: 1.0
    potential_budget: 0.0
    final_length_budget: 0.0
    waypoint_budget: 0.0
    termination_penalty: 0.1
    spin_weight: 0.0
    spin_floor_weight: 0.2
    spin_floor_nmean: 1.0
    plane_weight: 0.2
    plane_scale_deg: 10.0
    config_weight: 0.2
    spacing_scale_deg: 10.0
    halo_weight: 0.1
    halo_scale_km: 100.0
    halo_mode_scale_km: 0.5
    length_weight: 0.0
    length_scale_m: 10.0
    thrust_weight: 0.02
    reel_power_weight: 0.01
    reel_limit_weight: 0.0
    momentum_weight: 0.0
  success:
    length_tolerance_m: 1.0
    length_tolerance_fraction: 0.02
    max_phi_deviation_deg: 20.0
    max_spacing_error_deg: 20.0
    min_final_spin_nmean: 1.0
    halo_tolerance_km: 1000.0
  termination:
    slack_tension_newton: 0.0
    min_separation_m: 5.0
    max_halo_deviation_km: 10000.0
  randomization:
    injection_position_km: 0.0
    injection_velocity_m_s: 0.0
    theta_noise_deg: 5.0
    phi_noise_deg: 2.0
    theta_rate_noise_nmean: 0.5
    phi_rate_noise_nmean: 0.2
    spin_range_nmean:
    - 8.0
    - 150.0
    srp_area_spread: 0.0
    mass_ratio_range: null
  srp:
    srp_enabled: false
    srp_include_mean: false
    solar_pressure_n_m2: 4.4536e-06
    parent_area_m2: 1.0
    sub_areas_m2: 1.0
    parent_reflectivity: 1.3
    sub_reflectivity: 1.3
  goal:
    goal_enabled: true
    goal_observation: flat
    goal_length_range_m:
    - 50.0
    - 500.0
    goal_max_length_factor: 4.0
    goal_max_length_ratio: 1.4
    goal_spin_range_nmean:
    - 8.0
    - 200.0
    goal_spin_tolerance: 0.15
    goal_momentum_fraction_range:
    - -1.0
    - 1.0
    goal_max_pump_days: 150.0
    goal_pump_efficiency: 0.5
    goal_budget_margin: 1.5
    goal_settle_days: 20.0
    goal_potential_budget: 2.0
    goal_reached_budget: 8.0
    goal_success_bonus: 150.0
  physics:
    equations: corrected
    rtol: 1.0e-10
    atol: 1.0e-13
    max_steps_per_interval: 20000
