# Version 2 of halo_stationkeeping: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored.
base: halo_stationkeeping
name: halo_stationkeeping_v2
description: "keep spin, plane and orbit for two halo periods with constant 200 m tethers; v2: reels relative to the schedule, halo held by the env, line thrust"
actuators:
  reel_command: schedule
  reel_target_span: 1.25   # the 200 m x (1 + 0.25 a): the v1 range, 150-250 m
  reel_target_scale: linear
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 0.4         # a reel-in speeds up at most at 0.4 x the tension's pace: saturated
                                     # actions flipped every step then drift the mean length +1.6 % of the
                                     # range (at 0.5: -8.3 %, 0.3: +18.3 %; tests/envs/test_actions.py)
  governor_spacing_gain: 4.0         # the shield damps the pair's spacing: saturated actions held 5 steps
                                     # desynchronise the pair (one tether spins up while the other counter-
                                     # rotates) until a tether slackens, and with the damper do not
                                     # (tests/envs/test_governor.py)
