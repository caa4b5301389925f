# expect: vary[ego.set_speed].choice[1]: must be a number (got 'fast')
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  ego.set_speed: {choice: [20, fast]}
