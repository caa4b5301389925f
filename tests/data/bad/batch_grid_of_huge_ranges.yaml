# expect: sampling: grid: 1e+15 grid cells, more than the 100000 runs
scenario: ../../../scenarios/seed_oncoming_car.yaml
seed: 1
sampling: grid
vary:
  traffic.lead.speed: {range: [0, 99999, 1]}
  traffic.lead.x: {range: [0, 99999, 1]}
  traffic.oncoming_car.x: {range: [0, 99999, 1]}
