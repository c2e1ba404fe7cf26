# localmotion tune bench/tune_pure_pursuit.yaml -o localmotion-out/tune-pp-bends
# pure_pursuit's lookahead schedule tuned on three bendy shapes: minimise the mean RMS
# cross-track error while every episode reaches its goal and no episode's RMS steering rate
# exceeds 0.05 rad/s (the defaults' worst is 0.038 rad/s, on figure_eight).
name: pp-bends
controller: pure_pursuit
scenarios: [hairpin, s_curve, figure_eight]
seeds: [0]
objective: {metric: rms_cross_track_m, aggregate: mean, direction: minimize}
constraints:
  - {metric: goal_reached, aggregate: min, ge: 1}
  - {metric: rms_steer_rate_radps, aggregate: max, le: 0.05}
trials: 60
sampler: tpe
sampler_seed: 0
