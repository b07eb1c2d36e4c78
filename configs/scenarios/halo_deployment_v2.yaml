# Version 2 of halo_deployment: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored.
base: halo_deployment
name: halo_deployment_v2
description: "deploy 50 m -> 500 m on the schedule of Eq. 27 while keeping spin and plane; v2: reels relative to the schedule, halo held by the env, line thrust"
actuators:
  reel_command: schedule
  spin_pump: true          # the env pumps the spin (and damps the spacing): the action sets the mean length
  reel_target_span: 2.0   # the scheduled length x 2^a
  reel_target_scale: log
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
reward:
  # the v1 recipe's training shaping, now the task's own reward (rank_margin 1.9 > 0)
  length_scale_m: 100.0
  length_weight: 1.0
  quality_budget: 5.0
  potential_budget: 1.0
  momentum_weight: 2.0
  final_length_budget: 1.0
  success_bonus: 100.0
