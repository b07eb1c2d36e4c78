# Version 2 of halo_stationkeeping_srp: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length over the task's range; the env's station-keeping loop holds the halo, the
# thrust action is a small correction on it, and only the thrust along the tether line is fired.
base: halo_stationkeeping_srp
name: halo_stationkeeping_srp_v2
description: "HaloStationkeeping under a differential solar radiation pressure (+-0.1 % area-to-mass); v2: target reels, halo held by the env, line thrust"
actuators:
  reel_command: target
  reel_target_range_m: [150.0, 250.0]   # action -1 asks for 150 m, +1 for 250 m
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
