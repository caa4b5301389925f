name: dense-left-lane
description: >
  A two-lane one-way road: a slow leader in the ego lane and a dense Poisson stream of faster
  SUMO cars in the left lane (1200 veh/h), whose drivers change lanes as SUMO's lane-change
  model wants, without keeping right (lcKeepRight 0: they do not all pull in ahead of the
  leader). The ego merges into a gap of that stream to pass; the SUMO drivers whose lane it
  enters react to it (reacts_to_ego, docs/cosim.md "Reactions to the ego").
road: {layout: one_way, length: 5000, lane_width: 3.5, speed_limit: 30.0}
simulation: {duration: 60, step: 0.05, seed: 3}
ego: {x: 300, speed: 19.44, set_speed: 24.0}
planner: {horizon: 40, replan_period: 2}
traffic:
  - {id: lead, lane: ego, x: 360, speed: 15.0, driver: constant}
flows:
  - {id: adjacent, lane: left, rate: 1200, speed: {mean: 27, std: 2.0}, driver: sumo,
     sumo_params: {lcKeepRight: 0.0}}
