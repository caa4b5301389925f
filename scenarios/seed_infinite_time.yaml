name: seed-infinite-time
description: >
  Report §5.2.1: 70 s, two leading vehicles, the second outside the first 40 s horizon; with
  re-optimisation every 2 s both are overtaken.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 70, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
# The report's planner takes the empty oncoming lane to stay empty beyond its sensors: these
# reproductions keep that assumption (unseen_oncoming: false). With the default, a car is
# assumed at the 1000 m detection range, at the speed limit, and the ego speeds up to be
# back before it (docs/planner.md "Corridor": "Unseen oncoming car").
planner: {horizon: 40, replan_period: 2, unseen_oncoming: false}
traffic:
  - {id: lead1, lane: ego, x: 160, speed: 15.0, driver: constant}
  - {id: lead2, lane: ego, x: 420, speed: 15.0, driver: constant}
