# expect: runs: duplicate key (lines 3 and 5)
scenario: ../../../scenarios/seed_oncoming_car.yaml
runs: 4
seed: 1
runs: 8
