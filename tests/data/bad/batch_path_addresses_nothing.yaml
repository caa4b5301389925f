# expect: traffic.nobody.speed
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  traffic.nobody.speed: {uniform: [12, 18]}
