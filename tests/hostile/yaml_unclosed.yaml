# unclosed brace
# expect: exit2
name: yaml_unclosed
components: {plant: {fmu: x
