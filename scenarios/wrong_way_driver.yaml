name: wrong-way-driver
description: >
  The ego starts in the oncoming lane of a two-way road and keeps it at 15 m/s (no planner: a
  wrong-way driver). An oncoming SUMO car at 20 m/s, kept in its lane, meets it head on. With
  reacts_to_ego (the default) it perceives the ego 5 s before contact and, 1 s later, brakes:
  it is nearly stopped when the ego, which never brakes, reaches it. With reacts_to_ego false
  SUMO takes the ego for a car driving its own way and brakes only in the last 1.2 s
  (docs/cosim.md "Reactions to the ego").
road: {layout: two_way, length: 3000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 30, step: 0.05, seed: 1}
ego: {x: 500, speed: 15.0, set_speed: 15.0, lane: left}
planner: {enabled: false}
traffic:
  - {id: oncoming, lane: left, x: 1300, speed: 20.0, driver: sumo, lane_changes: false}
