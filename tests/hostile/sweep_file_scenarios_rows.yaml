# three scenarios of 500 000 points (the limit counted per scenario)
# expect: exit2
# args: sweep scenarios/sweep_file_scenarios_rows.yaml --serial
sweep:
  name: s_hostile
  scenarios: [lag_loop, lag_loop, lag_loop]
  vary:
    plant.y: 0:1:500000
