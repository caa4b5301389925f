name: report-section5
description: >
  The report's own §5 case (§5.1-5.2, Figs. 17-24): the ego keeps its 70 km/h (19.4444 m/s,
  its set speed and the speed it starts at, as in the report's Fig. 20), one slower leader at
  54 km/h (15 m/s) 100 m ahead in its lane, no other traffic; a 40 s horizon, the trajectory
  re-optimised every 2 s (§5.2; replan_period null gives §5.1). The report does not give the
  leader's speed or distance: these are the ones whose manoeuvre spans the report's figures,
  about 600 m and 30 s at 70 km/h (README "The report's §5 case").
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 19.4444, set_speed: 19.4444, vehicle: volvo_s60}
# The report's planner takes the empty oncoming lane to stay empty beyond its sensors: these
# reproductions keep that assumption (unseen_oncoming: false). With the default, a car is
# assumed at the 1000 m detection range, at the speed limit, and the ego speeds up to be
# back before it (docs/planner.md "Corridor": "Unseen oncoming car").
planner: {horizon: 40, replan_period: 2, unseen_oncoming: false}
traffic:
  - {id: lead, lane: ego, x: 200, speed: 15.0, driver: constant}
