# localmotion bench bench/sweep_2000.yaml --workers 2 --no-plots -o localmotion-out/sweep-2000
# A parameter sweep as users run one: pure_pursuit's lookahead schedule on a 10 x 10 grid, on
# five built-in shapes, four perturbed starts each: 100 x 5 x 4 = 2,000 kinematic episodes,
# every one on the batched engine (`--engine scalar` runs them on the scalar loop instead).
name: sweep2000
controllers:
  - type: pure_pursuit
    lookahead_m: [0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9, 2.1]
    lookahead_gain_s: [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
scenarios: [s_curve, hairpin, figure_eight, lane_change, sinusoid]
seeds: [0, 1, 2, 3]
perturbation: {lateral_std_m: 0.15, yaw_std_rad: 0.05}
