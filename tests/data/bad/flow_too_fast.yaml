# expect: flows[0].speed: its fastest draw, mean + 3 std = 84 m/s, is above 70 m/s
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 20, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
flows:
  - {id: f, lane: left, rate: 600, speed: {mean: 69, std: 5}, driver: constant}
