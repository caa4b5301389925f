# expect: not UTF-8
name: café
simulation: {duration: 20}
