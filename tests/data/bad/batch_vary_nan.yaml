# expect: vary[traffic.lead.speed].uniform: lo and hi must be finite numbers
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  traffic.lead.speed: {uniform: [.nan, 18]}
