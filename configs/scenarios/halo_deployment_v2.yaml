# Version 2 of halo_deployment: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length over the task's range, and only the thrust along the tether line is fired.
base: halo_deployment
name: halo_deployment_v2
description: "deploy 50 m -> 500 m on the schedule of Eq. 27 while keeping spin and plane; v2: target reels, line thrust"
actuators:
  reel_command: target
  reel_target_range_m: null   # the length limits: action -1 asks for min_tether_length_m, +1 for max_tether_length_m
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
