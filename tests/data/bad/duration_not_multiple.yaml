# expect: simulation.duration: must be a multiple of simulation.step
name: bad
simulation: {duration: 10.03, step: 0.05}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
