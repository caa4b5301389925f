# Planner against SUMO's own driver on a one-way road with a dense stream of faster SUMO cars
# in the left lane that change lanes among themselves (scenarios/dense_left_lane.yaml), over
# the stream's density: 600-1800 veh/h, 8 seeds per cell of the grid; paired: both drivers meet
# the same stream (the same seed).
#   cosim batch scenarios/batch_dense_left_lane.yaml --out runs/dense_left_lane
#   cosim report runs/dense_left_lane               # summary.md + comparison.md
scenario: dense_left_lane.yaml
runs: 80
seed: 11
sampling: grid
vary:
  ego.driver: {choice: [planner, sumo]}
  flows.adjacent.rate: {range: [600, 1800, 300]}    # veh/h
group_by: [ego.driver, flows.adjacent.rate]
paired: [ego.driver]
