name: seed-multiple-reoptimisation
description: >
  Report §5.2: the seed case of §5.1 with the trajectory re-optimised every 2 s.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
planner: {horizon: 40, replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
