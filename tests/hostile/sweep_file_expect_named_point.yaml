# an expectation named like the point column (overwrote it)
# expect: exit2
# args: sweep scenarios/sweep_file_expect_named_point.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [1]
  expect:
    - {metric: final_value, signal: "plant.x[1]", below: 0.5, claim: "decays", name: point}
