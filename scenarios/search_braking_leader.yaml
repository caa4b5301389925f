# The braking-leader family of batch_braking_leader.yaml, the planner only, searched for its
# lowest min TTC (a collision ranks below any): Optuna's TPE sampler, 60 runs.
#   cosim search scenarios/search_braking_leader.yaml --out runs/search_braking_leader
#   cosim estimate runs/search_braking_leader --runs 500 --below 1.0
# bench/search_vs_random.py compares it with random sampling on the same budget.
scenario: brake_approach_oncoming.yaml
runs: 60
seed: 1
sampler: tpe
objective: {minimise: min_ttc_s}
vary:
  traffic.lead.speed_changes.0.at: {uniform: [2, 12]}      # s, when the leader brakes
  traffic.lead.speed_changes.0.speed: {uniform: [5, 14]}   # m/s, down to
  traffic.lead.speed_changes.0.accel: {uniform: [2, 6]}    # m/s^2, how hard
  traffic.oncoming_car.x: {uniform: [700, 1700]}           # m (600-1600 m ahead of the ego)
name: search-braking-leader
