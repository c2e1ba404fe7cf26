# Luxembourg City (sumo_scenarios/luxembourg; build it once with
# `python sumo_scenarios/build.py luxembourg`): 20 random routes of 0.7-2 km, one per seed, in
# random traffic, each driven by every built-in controller at the road's speed (the pursuit
# laws with the bundled roads' lookahead settings) and by SUMO's own driver on the same route,
# departure and traffic (`sumo_driver`, the baseline; listed first so its figures come first).
# Routes holding a turn the ego cannot make within its lanes are drawn again, for the
# controllers and SUMO's driver alike.
name: luxembourg
controllers:
  - sumo_driver
  - {type: pure_pursuit, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: adaptive_pure_pursuit, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: pure_pursuit_circle, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: regulated_pure_pursuit, lookahead_m: 2.5, lookahead_gain_s: 0.35, max_lookahead_m: 12.0}
  - {type: stanley}
scenarios:
  - ../sumo_scenarios/luxembourg/luxembourg.yaml
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
