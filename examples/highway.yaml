# highway-env's highway: 500 m of the ego's lane at up to 25 m/s, following the traffic ahead.
scenario:
  type: highway
  env: {id: highway-v0, path_length_m: 500}
  time_limit_s: 40
controller:
  type: adaptive_pure_pursuit
  target_speed_mps: 25.0
  lookahead_m: 6.0
  lookahead_gain_s: 0.6
  max_lookahead_m: 30.0
