# A column of three (scenarios/platoon.yaml): where the vehicles are, how long the truck is, how
# dense the oncoming stream; the planner with its defaults, with 30 s allowed in the left lane,
# and with 2000 m of sight as well, beside SUMO's own driver, all on the same draws and seed
# (paired). SUMO's driver ignores the planner's settings: its four rows are the same runs.
#   cosim batch scenarios/batch_platoon.yaml --out runs/platoon
#   cosim report runs/platoon --columns runs,success_rate,collision_rate,min_ttc_s_p05,...
scenario: platoon.yaml
runs: 40                  # points, x 2 drivers x 2 x 2 planner settings
seed: 5
sampling: lhs
vary:
  traffic.p1.x: {uniform: [160, 190]}        # m (the ego starts at 100 m)
  traffic.p2.x: {uniform: [205, 240]}        # m
  traffic.p3.x: {uniform: [255, 300]}        # m
  traffic.p2.length: {uniform: [7, 18]}      # m, the truck
  flows.oncoming.rate: {uniform: [50, 400]}  # veh/h
  ego.driver: {choice: [planner, sumo]}
  planner.max_time_in_left: {choice: [15, 30]}       # s (15: the default)
  planner.detection_range: {choice: [1000, 2000]}    # m (1000: the default)
pair_by: [ego.driver, planner.max_time_in_left, planner.detection_range]
group_by: [ego.driver, planner.max_time_in_left, planner.detection_range]
