# expect: traffic[0].width: wider than a lane
name: bad
road: {lane_width: 2.5}
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0, width: 1.8}
traffic:
  - {id: a, lane: ego, x: 200, speed: 10, width: 3.0}
