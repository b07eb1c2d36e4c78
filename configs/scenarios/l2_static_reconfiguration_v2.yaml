# Version 2 of l2_static_reconfiguration: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored.
base: l2_static_reconfiguration
name: l2_static_reconfiguration_v2
description: "deploy 10 km -> 50 km and retrieve back on the linear schedule of Eq. 26 at L2; v2: reels relative to the schedule, halo held by the env, line thrust"
actuators:
  reel_command: schedule
  reel_target_span: 1.5   # the scheduled length x (1 + 0.5 a): the controller's turnaround needs more than 1.25 (0 % of episodes); with noise of std 0.1 it wins 100 %
  reel_target_scale: linear
  reel_target_time_days: 13.5   # the servo: at 15 days no held action came closer to the 50 km turnaround than
                                # -0.7 km (tolerance 1 km: a policy had to pay out at the limit all the way); at
                                # 13.5 held actions from 0.6 to 1 make it, near 1 at +0.2 km; 0 misses it by 10 km
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 1.25        # a reel-in speeds up at most 1.25x the tension's pace: the faster servo's
                                     # reversals drift zero-mean noise outward; uniform actions redrawn every step,
                                     # by day 200: +5.6 % of the 40 km range at a pace of 1, +3.5 % at 1.25, +2.5 % at
                                     # 1.35; saturated ones -2.1, -4.0 and -5.5 %
  # no governor_payout_pace: at 1.0 the controller with action noise of std 0.3 wins 50 % of 64 episodes
  # (0 % without), but with the 15-day servo the PPO recipe's seed 0 then ended at 0 % held out (64 % its
  # best validation model)
reward:
  # the training recipes' shaping, now the task's own reward (rank_margin 1.8 > 0: the success
  # bonus still outweighs every shaping term).  v1's terms hardly price the schedule: the
  # zero action's servo lag (11 km at the turnaround) saturates a 200 m length scale, and the
  # turnaround, checked at one step, is priced by no per-step term
  length_scale_m: 2000.0       # 2 % of 50 km is 1 km; the lags to close are km
  length_weight: 1.0
  quality_budget: 5.0
  potential_budget: 1.0
  waypoint_budget: 3.0         # paid at the turnaround: 3 x (1 - its length badness)
  success_bonus: 120.0
