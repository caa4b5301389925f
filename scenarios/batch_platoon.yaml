# A column of three (scenarios/platoon.yaml): where the vehicles are, how long the truck is, how
# dense the oncoming stream; each point run with four variants on the same draws and seed
# (paired): the planner with its defaults, with 30 s allowed in the left lane, and with 2000 m
# of sight as well, and SUMO's own driver.
#   cosim batch scenarios/batch_platoon.yaml --out runs/platoon
#   cosim report runs/platoon --columns runs,success_rate,collision_rate,min_ttc_s_p05,...
scenario: platoon.yaml
runs: 40                  # points, x 4 variants
seed: 5
sampling: lhs
vary:
  traffic.p1.x: {uniform: [160, 190]}        # m (the ego starts at 100 m)
  traffic.p2.x: {uniform: [205, 240]}        # m
  traffic.p3.x: {uniform: [255, 300]}        # m
  traffic.p2.length: {uniform: [7, 18]}      # m, the truck
  flows.oncoming.rate: {uniform: [50, 400]}  # veh/h
variants:
  defaults: {}                                             # 15 s in the left lane, 1000 m
  30 s in the left lane: {planner.max_time_in_left: 30}
  30 s and 2000 m: {planner.max_time_in_left: 30, planner.detection_range: 2000}
  SUMO's driver: {ego.driver: sumo}
