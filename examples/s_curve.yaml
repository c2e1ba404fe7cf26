# A car-sized bicycle on an S-curve: it starts 0.5 m left of the path, plus a random offset
# drawn from the seed (`--seed N` draws another), and follows it with adaptive pure pursuit.
seed: 3
scenario:
  type: kinematic
  path: {type: s_curve, radius_m: 5.0}
  vehicle: {type: bicycle, wheelbase_m: 2.7, max_steer_rad: 0.6, max_speed_mps: 8.0}
  initial_offset: {lateral_m: 0.5}
  perturbation: {lateral_std_m: 0.2}
controller:
  type: adaptive_pure_pursuit
  target_speed_mps: 4.0
  lookahead_m: 2.0
  max_lookahead_m: 8.0
