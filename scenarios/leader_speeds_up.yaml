name: leader-speeds-up
description: >
  The seed case with an oncoming stream, but the leader speeds up from 15 to 21 m/s at 2 m/s^2
  from t = 6 s, as the ego draws level with it: the pass the planner started no longer fits
  before the oncoming cars, and it aborts back behind a leader that is pulling away (the
  family: scenarios/batch_leader_speeds_up.yaml). The leader stays below the ego's set speed, so
  it never runs into the ego once passed (a constant driver holds its script whatever happens).
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 60, step: 0.05, seed: 3}
ego: {x: 100, speed: 19.44, set_speed: 24.0}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant,
     speed_changes: [{at: 6, speed: 21, accel: 2}]}
flows:
  - {id: oncoming, lane: left, rate: 300, speed: {mean: 22, std: 1.5}, driver: sumo}
