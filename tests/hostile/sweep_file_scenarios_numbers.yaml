# scenarios: a list of numbers
# expect: exit2
# args: sweep scenarios/sweep_file_scenarios_numbers.yaml --serial
sweep:
  name: s_hostile
  scenarios: [1, 2]
  vary:
    plant.y: [1]
