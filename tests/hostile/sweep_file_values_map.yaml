# axis values that are a mapping
# expect: exit2
# args: sweep scenarios/sweep_file_values_map.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: {values: {a: 1}}
