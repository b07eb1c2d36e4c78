# Version 2 of halo_stationkeeping_srp: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length over the task's range, and only the thrust along the tether line is fired.
base: halo_stationkeeping_srp
name: halo_stationkeeping_srp_v2
description: "HaloStationkeeping under a differential solar radiation pressure (+-0.1 % area-to-mass); v2: target reels, line thrust"
actuators:
  reel_command: target
  reel_target_range_m: [150.0, 250.0]   # action -1 asks for 150 m, +1 for 250 m
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
