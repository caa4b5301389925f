# expect: name: required field is missing
road: {layout: two_way}
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
