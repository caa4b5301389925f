name: platoon
description: >
  A column of three slow vehicles, a car, a 12 m truck and a car, at 17 m/s, SUMO drivers that
  keep their lane, too close to each other to return in between; a sparse oncoming stream
  (200 veh/h). The ego (set speed 24 m/s) can only pass all three at once, in a pass of 20 s or
  more. The sensors cover 2000 m of the straight road; the planner trusts its own detection
  range (1000 m by default) of it.
road: {layout: two_way, length: 6000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 120, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 24.0, sensor_range: 2000}
traffic:
  - {id: p1, lane: ego, x: 170, speed: 17.0, driver: sumo, lane_changes: false}
  - {id: p2, lane: ego, x: 215, speed: 17.0, vtype: truck, length: 12.0, width: 2.5, driver: sumo, lane_changes: false}
  - {id: p3, lane: ego, x: 265, speed: 17.0, driver: sumo, lane_changes: false}
flows:
  - {id: oncoming, lane: left, rate: 200, speed: {mean: 21, std: 1.5}, driver: sumo}
