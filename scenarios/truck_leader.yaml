name: truck-leader
description: >
  A 16.5 m truck at 18 m/s ahead of the ego, in a sparse oncoming stream (150 veh/h): a long
  critical zone and a longer stay in the left lane.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 90, step: 0.05, seed: 5}
ego: {x: 100, speed: 20.0, set_speed: 24.0}
traffic:
  - {id: truck, lane: ego, x: 170, speed: 18.0, length: 16.5, width: 2.55, driver: constant}
flows:
  - {id: oncoming, lane: left, rate: 150, speed: {mean: 21, std: 1.5}, driver: sumo}
