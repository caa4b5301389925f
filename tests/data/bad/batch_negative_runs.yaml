# expect: runs
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: -5
seed: 1
vary:
  ego.set_speed: {uniform: [20, 24]}
