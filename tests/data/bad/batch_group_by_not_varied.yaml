# expect: group_by
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
vary:
  ego.set_speed: {uniform: [20, 24]}
group_by: [road.length]
