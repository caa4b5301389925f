name: braking-leader
description: >
  Following a leader that brakes hard (4 m/s^2) from 20 to 5 m/s at t = 15 s, with an oncoming
  car that forbids an overtake. The ego must brake and keep a safe gap.
road: {layout: two_way, length: 3000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 2}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
traffic:
  - id: lead
    lane: ego
    x: 145
    speed: 20.0
    driver: constant
    speed_changes:
      - {at: 15, speed: 5, accel: 4}
flows:
  - {id: oncoming, lane: left, rate: 1500, speed: {mean: 20, std: 1.0}, driver: sumo}
