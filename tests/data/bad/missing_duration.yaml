# expect: simulation.duration: required field is missing
name: bad
simulation: {step: 0.05}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
