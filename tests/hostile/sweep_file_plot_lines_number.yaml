# plot lines: a number
# expect: exit2
# args: sweep scenarios/sweep_file_plot_lines_number.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [1, 2]
  plot: {lines: 5}
