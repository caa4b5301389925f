# expect: simulation.step: must be at least 0.001 s
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 1, step: 0.0005, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
