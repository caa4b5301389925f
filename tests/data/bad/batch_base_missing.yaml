# expect: scenario
scenario: no_such_base.yaml
runs: 4
seed: 1
vary:
  ego.set_speed: {uniform: [20, 24]}
