# an axis unit that is a list
# expect: exit2
# args: sweep scenarios/sweep_file_unit_list.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: {values: "1,2", unit: [m]}
