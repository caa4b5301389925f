# Planner against SUMO's own driver behind a slow leader in an oncoming Poisson stream of
# 0-600 veh/h (scenarios/oncoming_stream.yaml), 10 seeds per cell of the grid.
#   cosim batch scenarios/batch_compare_oncoming_flow.yaml --out runs/compare_flow
scenario: oncoming_stream.yaml
runs: 140
seed: 7
sampling: grid
vary:
  ego.driver: {choice: [planner, sumo]}
  flows.oncoming.rate: {range: [0, 600, 100]}      # veh/h
group_by: [ego.driver, flows.oncoming.rate]
