# Sight distance: the oncoming-stream case (scenarios/oncoming_stream.yaml) with the ego's
# sensors covering 250, 400, 600 or 1000 m of the road ahead, each point run with each range on
# the same draws and seed (paired), and SUMO's own driver beside the planner (SUMO's lane-change
# model sees the whole network, whatever the sensor range: it is the omniscient baseline).
# The oncoming drivers do not react to the ego (the non-cooperative case).
#   cosim batch scenarios/batch_sight_distance.yaml --out runs/sight_distance
#   cosim report runs/sight_distance --by ego.driver --by ego.sensor_range
scenario: oncoming_stream.yaml
runs: 40                  # points, x 4 ranges x 2 drivers
seed: 11
sampling: lhs
vary:
  flows.oncoming.rate: {uniform: [100, 600]}       # veh/h
  flows.oncoming.reacts_to_ego: {choice: [false]}
  ego.sensor_range: {choice: [250, 400, 600, 1000]}   # m
  ego.driver: {choice: [planner, sumo]}
pair_by: [ego.driver, ego.sensor_range]
group_by: [ego.driver, ego.sensor_range]
