# vary: a number
# expect: exit2
# args: sweep scenarios/sweep_file_vary_number.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary: 5
