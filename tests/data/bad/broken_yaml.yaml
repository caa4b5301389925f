# expect: invalid YAML: line 4
name: bad
road: {layout: two_way
simulation: {duration: 20}
