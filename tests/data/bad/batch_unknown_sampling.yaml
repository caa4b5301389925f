# expect: sampling
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
sampling: sobol
vary:
  ego.set_speed: {uniform: [20, 24]}
