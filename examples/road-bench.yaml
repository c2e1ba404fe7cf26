# Three controllers with road settings on two bundled SUMO scenarios, in traffic:
# 3 controllers x 2 scenarios x 2 seeds (SUMO's traffic randomness) = 12 episodes.
name: road
controllers:
  - {type: pure_pursuit, target_speed_mps: 16.67, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: regulated_pure_pursuit, target_speed_mps: 16.67, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: stanley, target_speed_mps: 16.67}
scenarios: [../sumo_scenarios/ring/ring.yaml, ../sumo_scenarios/rural/rural.yaml]
seeds: [0, 1]
