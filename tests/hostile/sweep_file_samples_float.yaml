# samples: a fraction
# expect: exit2
# args: sweep scenarios/sweep_file_samples_float.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: normal(0,1)
  samples: 1.5
