# expect: runs: at most 100000 runs per batch (got 1000000000)
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 1000000000
seed: 1
vary:
  traffic.lead.speed: {uniform: [12, 18]}
