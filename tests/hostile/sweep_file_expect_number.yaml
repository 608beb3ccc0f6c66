# the expect key given as a number
# expect: exit2
# args: sweep scenarios/sweep_file_expect_number.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [1]
  expect: 5
