# expect: vary[traffic.lead.speed].range: 1e+301 values, more than 100000
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  traffic.lead.speed: {range: [0, 10, 1.0e-300]}
