# expect: planner.horizn: unknown key (did you mean 'horizon'?)
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 10}
ego: {x: 0, speed: 20, set_speed: 22}
planner: {horizn: 30}
