# halo_reconfiguration with a flat observation (the observation, then the goal's encoded
# errors and the goal itself), for on-policy algorithms that take a Box.
base: halo_reconfiguration
name: halo_reconfiguration_flat
description: "goal-conditioned reconfiguration on the halo, flat observation"
goal:
  goal_observation: flat
