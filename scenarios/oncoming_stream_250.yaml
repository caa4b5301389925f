name: oncoming-stream-250
description: >
  A slow leader (13 m/s) and a Poisson stream of 250 oncoming SUMO cars per hour; the ego wants
  24 m/s. It waits in ACC and overtakes through the gaps the stream leaves.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 120, step: 0.05, seed: 11}
ego: {x: 100, speed: 19.44, set_speed: 24.0}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 13.0, driver: constant}
flows:
  - {id: oncoming, lane: left, rate: 250, speed: {mean: 20, std: 1.5}, driver: sumo}
