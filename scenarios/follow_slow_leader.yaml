name: follow-slow-leader
description: >
  A slower leader 80 m ahead and an oncoming stream dense enough that the planner finds no
  safe gap at first; the ego closes in and follows in adaptive cruise control at its time gap.
road: {layout: two_way, length: 3000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 60, step: 0.05, seed: 3}
ego: {x: 100, speed: 22.0, set_speed: 22.0}
control: {time_gap: 1.5}
planner: {replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 180, speed: 15.0, driver: constant}
flows:
  - {id: oncoming, lane: left, rate: 1200, speed: {mean: 22, std: 1.0}, driver: sumo}
