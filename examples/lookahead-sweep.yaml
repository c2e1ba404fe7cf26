# Pure pursuit at three lookahead distances against adaptive pure pursuit, on two kinematic
# scenarios, three perturbed starts each: 4 controllers x 2 scenarios x 3 seeds = 24 episodes.
name: lookahead-sweep
controllers:
  - {type: pure_pursuit, lookahead_m: [0.5, 1.0, 2.0]}
  - adaptive_pure_pursuit
scenarios: [lesson, hairpin]
seeds: [0, 1, 2]
perturbation: {lateral_std_m: 0.2, yaw_std_rad: 0.05}
