# a list of lists as values
# expect: exit2
# args: sweep scenarios/sweep_file_values_nested.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [[1, 2], [3]]
