# The classic comparison (Snider 2009) on a dynamic car: speed, steering dead time and pose
# noise, swept over the built-in controllers on CommonRoad's BMW 320i (single-track model with
# linear tyres). Run: localmotion bench examples/speed-study.yaml   (see docs/vehicles.md)
name: speed-study
controllers:
  - {type: pure_pursuit, lookahead_m: 3.0, lookahead_gain_s: 0.8, max_lookahead_m: 30.0}
  - {type: pure_pursuit_circle, lookahead_m: 3.0, lookahead_gain_s: 0.8, max_lookahead_m: 30.0}
  - {type: adaptive_pure_pursuit, lookahead_m: 3.0, lookahead_gain_s: 0.8, max_lookahead_m: 30.0}
  - {type: regulated_pure_pursuit, lookahead_m: 3.0, lookahead_gain_s: 0.8, max_lookahead_m: 30.0}
  - stanley
speeds_mps: [5.0, 10.0, 20.0, 30.0]
seeds: [0, 1]                   # each seed draws another random road
scenarios:
  - &road
    name: ideal
    type: kinematic
    path: {type: random, length_m: 400.0, max_curvature_1pm: 0.01, correlation_m: 40.0}
    vehicle: {type: single_track, parameters: bmw_320i, max_speed_mps: 30.0}
    time_limit_s: 150.0
  - <<: *road
    name: delay-0.1s
    vehicle: {type: single_track, parameters: bmw_320i, max_speed_mps: 30.0,
              actuators: {steer_delay_s: 0.1}}
  - <<: *road
    name: delay-0.2s
    vehicle: {type: single_track, parameters: bmw_320i, max_speed_mps: 30.0,
              actuators: {steer_delay_s: 0.2}}
  - <<: *road
    name: noise-0.1m
    vehicle: {type: single_track, parameters: bmw_320i, max_speed_mps: 30.0,
              sensing: {position_std_m: 0.1, yaw_std_rad: 0.01}}
