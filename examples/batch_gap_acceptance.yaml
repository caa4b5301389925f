# The QP planner against the rule-based gap-acceptance planner of examples/gap_acceptance.py on
# the seed family (a slower leader, one oncoming car), paired: each sampled point is run with
# both planners on the same draws and seed. Run from the repository root:
#   cosim batch examples/batch_gap_acceptance.yaml --out runs/gap_acceptance
#   cosim report runs/gap_acceptance          # summary, comparison and paired tables
scenario: ../scenarios/seed_oncoming_car.yaml
runs: 20                  # sampled points; x 2 planners = 40 runs
seed: 14
sampling: random
vary:
  planner.class: {choice: [qp, "examples.gap_acceptance:GapAcceptancePlanner"]}
  traffic.lead.speed: {uniform: [12, 20]}          # m/s
  traffic.oncoming_car.x: {uniform: [400, 2400]}   # m
pair_by: [planner.class]
group_by: [planner.class]
