# Planner against SUMO's own driver behind a slow leader in an oncoming Poisson stream of
# 0-600 veh/h (scenarios/oncoming_stream.yaml), 10 seeds per cell of the grid, with oncoming
# drivers that react to the ego (reacts_to_ego: true, the default) and with the non-cooperative
# worst case (false; docs/cosim.md "Reactions to the ego"). Paired: the four runs of a rate and
# repetition share their seed, so they meet the same oncoming stream.
#   cosim batch scenarios/batch_compare_oncoming_flow.yaml --out runs/compare_flow
scenario: oncoming_stream.yaml
runs: 280
seed: 7
sampling: grid
vary:
  ego.driver: {choice: [planner, sumo]}
  flows.oncoming.reacts_to_ego: {choice: [true, false]}
  flows.oncoming.rate: {range: [0, 600, 100]}      # veh/h
group_by: [ego.driver, flows.oncoming.reacts_to_ego, flows.oncoming.rate]
paired: [ego.driver, flows.oncoming.reacts_to_ego]
