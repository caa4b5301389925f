# expect: simulation.step: must be > 0
name: bad
simulation: {duration: 20, step: -0.05}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
