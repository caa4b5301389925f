name: oncoming-stream
description: >
  A slow leader and a Poisson stream of oncoming SUMO cars (300 veh/h). The ego waits in ACC
  until the stream leaves a gap long enough for a verified overtake.
road: {layout: two_way, length: 5000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 90, step: 0.05, seed: 7}
ego: {x: 100, speed: 19.44, set_speed: 22.0}
traffic:
  - {id: lead, lane: ego, x: 160, speed: 15.0, driver: constant}
flows:
  - {id: oncoming, lane: left, rate: 300, speed: {mean: 22, std: 1.5}, driver: sumo}
