# A 3 x 3 grid town with random traffic, built by make_town.sh next to this file.
scenario:
  type: sumo
  net_file: town.net.xml
  routes_files: [town.rou.xml]
  route_edges: [A0B0, B0B1, B1C1, C1C2]   # edge IDs in driving order
  time_limit_s: 120
controller:
  type: pure_pursuit
  target_speed_mps: 13.89
  lookahead_m: 2.5
  lookahead_gain_s: 0.35
  max_lookahead_m: 12.0
