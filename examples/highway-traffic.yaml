# highway-env in traffic: every built-in controller with only its speed set (each drives the
# scenario's road_speed_mps: 25 m/s on the highway, 8 m/s at the roundabout and the
# intersection), the backend's defaults otherwise, on ten seeds of each environment:
# 5 controllers x 3 scenarios x 10 seeds = 150 episodes (the intersection's cost most: 15-40 s
# of CPU each). Run with `localmotion bench examples/highway-traffic.yaml --no-plots`; the
# summary gives each controller's goals and collisions per scenario.
name: highway-traffic
controllers:
  - adaptive_pure_pursuit
  - pure_pursuit
  - pure_pursuit_circle
  - regulated_pure_pursuit
  - stanley
scenarios:
  - name: highway-v0
    type: highway
    env: {id: highway-v0, path_length_m: 500}
    road_speed_mps: 25.0
    time_limit_s: 60
  - name: roundabout-v1
    type: highway
    env: {id: roundabout-v1}
    road_speed_mps: 8.0
    time_limit_s: 60
  - name: intersection-v2
    type: highway
    env: {id: intersection-v2}
    road_speed_mps: 8.0
    time_limit_s: 60
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
