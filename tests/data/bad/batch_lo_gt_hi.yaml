# expect: vary[traffic.lead.speed].uniform: lo > hi
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  traffic.lead.speed: {uniform: [18, 12]}
