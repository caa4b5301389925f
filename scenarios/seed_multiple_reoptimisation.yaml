name: seed-multiple-reoptimisation
description: >
  Report §5.2: the seed case of §5.1 with the trajectory re-optimised every 2 s.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.44, set_speed: 22.0, vehicle: volvo_s60}
# The report's planner takes the empty oncoming lane to stay empty beyond its sensors: these
# reproductions keep that assumption (unseen_oncoming: false). With the default, a car is
# assumed at the 1000 m detection range, at the speed limit, and the ego speeds up to be
# back before it (docs/planner.md "Corridor": "Unseen oncoming car").
planner: {horizon: 40, replan_period: 2, unseen_oncoming: false}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
