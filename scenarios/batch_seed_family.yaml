# The seed case (scenarios/seed_oncoming_car.yaml: one slower leader, one oncoming car, the
# plan re-optimised every 2 s) over a Latin hypercube of the leader's speed and the oncoming
# car's initial position (its distance ahead of the ego is x - 100 m).
#   cosim batch scenarios/batch_seed_family.yaml --out runs/seed_family
#   cosim report runs/seed_family --plot
scenario: seed_oncoming_car.yaml
runs: 200
seed: 42
sampling: lhs
vary:
  traffic.lead.speed: {uniform: [12, 20]}          # m/s (the ego's set speed is 22)
  traffic.oncoming_car.x: {uniform: [400, 2500]}   # m
