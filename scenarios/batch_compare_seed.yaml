# Planner against SUMO's own driver (the baseline, ego.driver: sumo) over the seed family of
# scenarios/batch_seed_family.yaml: one slower leader and one oncoming car whose distance varies.
# A full grid: both drivers meet exactly the same leader speeds and oncoming distances, and the
# traffic is scripted (driver: constant), so the comparison is paired.
#   cosim batch scenarios/batch_compare_seed.yaml --out runs/compare_seed
#   cosim report runs/compare_seed --plot          # summary.md + comparison.md, plots/
scenario: seed_oncoming_car.yaml
seed: 2016
sampling: grid
vary:
  ego.driver: {choice: [planner, sumo]}
  traffic.lead.speed: {range: [12, 20, 2]}          # m/s, 5 values
  traffic.oncoming_car.x: {range: [400, 2400, 250]} # m, 9 values: 300-2300 m ahead of the ego
group_by: [ego.driver, traffic.oncoming_car.x]
