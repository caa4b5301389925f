# Oncoming-flow density sweep: scenarios/oncoming_stream.yaml (a slow leader and a Poisson
# stream of oncoming SUMO cars) at 0 to 900 veh/h, 10 runs (10 seeds) per rate.
#   cosim batch scenarios/batch_oncoming_density.yaml --out runs/oncoming_density
#   cosim report runs/oncoming_density --plot
scenario: oncoming_stream.yaml
runs: 70                                   # 7 rates x 10 seeds (the grid is cycled)
seed: 7
sampling: grid
vary:
  flows.oncoming.rate: {range: [0, 900, 150]}   # vehicles per hour
group_by: [flows.oncoming.rate]
