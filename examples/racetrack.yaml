# highway-env's racetrack (racetrack-v1): one lap of the ego's lane at 10 m/s, about 40 s.
scenario:
  type: highway
  env: {id: racetrack-v1}
  time_limit_s: 60
controller:
  type: pure_pursuit
  target_speed_mps: 10.0
  lookahead_m: 4.0
  lookahead_gain_s: 0.4
  max_lookahead_m: 12.0
