# Luxembourg City from OpenStreetMap (see NOTICE), built by `python sumo_scenarios/build.py
# luxembourg`: signalised and priority junctions, roundabouts, ramps, tight urban turns. Random
# traffic (a car every 1.2 s from t = 0); the ego departs at 200 s on a route of 0.7-2 km drawn
# from the episode's seed, so each seed of a benchmark drives another route.
scenario:
  type: sumo
  net_file: luxembourg.net.xml
  routes_files: [luxembourg.rou.xml]
  random_route: {min_length_m: 700, max_length_m: 2000}
  depart_time_s: 200
  time_limit_s: 400
  sumo:
    step_length_s: 0.1
# Pure-pursuit settings for road speeds; `--controller NAME` swaps the law and keeps them.
controller:
  type: pure_pursuit
  lookahead_m: 2.5
  lookahead_gain_s: 0.35
  max_lookahead_m: 12.0
  goal_tolerance_m: 0.5
  goal_decel_mps2: 2.0
