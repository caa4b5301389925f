name: seed-oncoming-car
description: >
  The seed case (ego at 70 km/h behind one slower leader, re-optimised every 2 s) with one
  oncoming car; the family of scenarios/batch_seed_family.yaml varies the leader's speed and
  the oncoming car's distance.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
planner: {horizon: 40, replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
  - {id: oncoming_car, lane: left, x: 1500, speed: 20.0, driver: constant}
