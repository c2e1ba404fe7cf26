name: lookahead-study          # output folder bench-<name>; default: the file's stem
controllers:
  - pure_pursuit               # a registered name, with its defaults ...
  - type: pure_pursuit         # ... or a config; a list value is a parameter grid
    name: pp-fixed             # optional label
    lookahead_gain_s: 0
    lookahead_m: [0.5, 1.0, 2.0]
    max_lookahead_m: 4.0
  - stanley
scenarios:
  - lesson                     # a built-in kinematic scenario ...
  - ../examples/s_curve.yaml   # ... a scenario or run file, relative to this file ...
  - type: kinematic            # ... or an inline scenario, with an optional name
    name: tight_circle
    path: {type: circle, radius_m: 3}
seeds: [0, 1, 2]
speeds_mps: [1.0, 2.0]         # optional: a grid over each controller's speed field
perturbation: {lateral_std_m: 0.1, yaw_std_rad: 0.05}   # optional
