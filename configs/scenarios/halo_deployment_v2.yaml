# Version 2 of halo_deployment: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored; the env pumps the
# spin (actuators.spin_pump), and the reward prices the angular momentum the end needs.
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
  # the task's own dense reward, so that it trains as it ranks (rank_margin 4.9 > 0: the
  # success bonus still outweighs every shaping term).  The plan that wins pays out early
  # (the pumping gains as l^2: the controller is at 125 m on day 46, the schedule at 64 m)
  # and spends the spin down to 1-4 n, so v1's per-step spin terms, which pay for spin kept,
  # and its schedule term each price the winning plan below the zero action; the spin
  # shortfall goes, the barrier moves down, and the potential adds, at twice the weight of
  # the schedule and the halo together, the angular momentum the final spin needs
  spin_weight: 0.0             # v1: 0.2, a shortfall below target_spin_nmean (10 n)
  spin_floor_nmean: 1.0        # v1: 2 (a barrier from 4 n down): now from 2 n, the criterion's 1 n at the end
  # length_scale_m stays v1's 10 m, the final tolerance: at 100 m the agents overshot the
  # final 500 m by 30-50 m (seed 0, 1.5e6 steps, validation seeds)
  quality_budget: 5.0          # v1: 0.5
  potential_budget: 2.0        # v1: 0.1
  momentum_weight: 2.0         # v1: 0 (off); the schedule and the halo weigh 1/2 each
  final_length_budget: 1.0     # v1: 0.1
  success_bonus: 150.0         # v1: 10
