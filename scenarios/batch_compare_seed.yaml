# Planner against SUMO's own driver (the baseline, ego.driver: sumo) over the seed family of
# scenarios/batch_seed_family.yaml: one slower leader and one oncoming car whose distance varies.
#   cosim batch scenarios/batch_compare_seed.yaml --out runs/compare_seed
#   cosim report runs/compare_seed --plot          # summary.md + comparison.md, plots/
scenario: seed_oncoming_car.yaml
runs: 200
seed: 2016
sampling: lhs
vary:
  ego.driver: {choice: [planner, sumo]}
  traffic.lead.speed: {uniform: [12, 20]}          # m/s
  traffic.oncoming_car.x: {uniform: [400, 2500]}   # m: 300-2400 m ahead of the ego
group_by: [ego.driver, traffic.oncoming_car.x]
