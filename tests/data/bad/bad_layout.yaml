# expect: road.layout: must be one of
name: bad
road: {layout: three_way}
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
