# an axis unit that is a number
# expect: exit2
# args: sweep scenarios/sweep_file_unit_number.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: {values: "1,2", unit: 5}
