name: gap-acceptance-seed
description: >
  The seed case of scenarios/seed_oncoming_car.yaml (ego at 70 km/h behind a leader at 15 m/s,
  one oncoming car) driven by the rule-based gap-acceptance planner of examples/gap_acceptance.py
  instead of the QP planner. Run from the repository root:
    cosim run examples/gap_acceptance_seed.yaml --plot
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
planner:
  class: "examples.gap_acceptance:GapAcceptancePlanner"
  replan_period: 1.0
  options: {pass_speed_gain: 5.0, safety_time: 4.0}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
  - {id: oncoming_car, lane: left, x: 1500, speed: 20.0, driver: constant}
