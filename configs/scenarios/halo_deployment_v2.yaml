# Version 2 of halo_deployment: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored.
base: halo_deployment
name: halo_deployment_v2
description: "deploy 50 m -> 500 m on the schedule of Eq. 27 while keeping spin and plane; v2: reels relative to the schedule, halo held by the env, line thrust"
actuators:
  reel_command: schedule
  reel_target_span: 4.0   # the scheduled length x 4^a: the halo pumping needs reel rates a smaller span does not reach at the short lengths (the controller wins 6, 56 and 94 % of held-out episodes with 1.5, 2 and 3, 100 % with 4); 'log' keeps a < 0 from asking for the floor
  reel_target_scale: log
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
