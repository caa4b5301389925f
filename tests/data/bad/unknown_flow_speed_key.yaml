# expect: flows[0].speed.sdt: unknown key (did you mean 'std'?)
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 10}
ego: {x: 0, speed: 20, set_speed: 22}
flows: [{id: f, lane: left, rate: 100, speed: {mean: 20, sdt: 1}}]
