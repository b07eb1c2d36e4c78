# Goal-conditioned reconfiguration on the southern Genesis halo: each episode draws a taut
# start and a goal (both tethers' lengths and the spin) from the physics of reeling and tidal
# pumping, with a time budget for it (goal section; docs/environments.md, "Goal-conditioned
# reconfiguration").  The actions do not depend on the goal, so that HER may relabel it: each
# reel action asks for the episode's start length x 10.5^a, the last action component sets the
# depth (and sign) of the env's spin pump, the env's station-keeping loop holds the halo and
# the thrust action is ignored.
base: halo_deployment
name: halo_reconfiguration
description: "goal-conditioned: take the pair from a drawn start to drawn lengths and spin within a drawn budget on the halo"
formation:
  tether_length_m: 100.0   # the schedule's reference length: each episode scales it to its start
  theta_deg: [0.0, 180.0]
task:
  length_schedule: [[0.0, 100.0]]
  interpolation: linear
  horizon_days: 400.0      # the longest budget
  control_interval_days: 1.0
  target_spin_nmean: 0.0   # the goal asks for the spin
actuators:
  reel_command: schedule
  reel_target_span: 10.5   # the start length x 10.5^a: the paper's 10x deployment and retrieval
                           # too (outside the drawn goals' 4x)
  reel_target_scale: log
  reel_target_time_days: 15.0
  spin_pump: true
  spin_pump_command: action   # the pump's depth is the last action component, either sign
  spin_pump_spacing_gain: 1.0 # the deployment's 4 destabilised fast pairs at 1-day steps in the
                              # goal controller's trials (docs/environments.md)
  thrust_frame: tether_line
  thrust_command: hold
  thrust_residual_share: 0.0
  governor_reel_in_pace: 0.5
reward:
  # the kernel's goal-free terms only: the goal pays through the goal section's budgets
  spin_weight: 0.0
  length_weight: 0.0
  spin_floor_nmean: 1.0
  quality_budget: 1.0      # the goal-free terms; the goal's budgets: goal section
  potential_budget: 0.0
  final_length_budget: 0.0
  waypoint_budget: 0.0
  success_bonus: 0.0
randomization:
  spin_range_nmean: [8.0, 150.0]   # fast short tethers can pay out 4x and keep 8 n
goal:
  goal_enabled: true
  goal_potential_budget: 4.0
  goal_reached_budget: 4.0
  goal_success_bonus: 150.0   # rank margin 15 - (1 + 2 x 4 + 4 + 0.1) = 1.9 > 0
