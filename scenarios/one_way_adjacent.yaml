name: one-way-adjacent
description: >
  A two-lane one-way road: a slow leader in the ego lane and a Poisson stream of faster
  same-direction SUMO cars in the left lane (kept in their lane: SUMO drivers would otherwise
  keep right and cut in); the ego overtakes through gaps in that stream.
road: {layout: one_way, length: 5000, lane_width: 3.5, speed_limit: 30.0}
simulation: {duration: 40, step: 0.05, seed: 3}
ego: {x: 300, speed: 19.44, set_speed: 24.0}
planner: {horizon: 40, replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 360, speed: 15.0, driver: constant}
flows:
  - {id: adjacent, lane: left, rate: 600, speed: {mean: 26, std: 1.5}, driver: sumo, lane_changes: false}
