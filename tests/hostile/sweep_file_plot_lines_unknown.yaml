# an unknown line column (was ignored, exit 0)
# expect: exit2
# args: sweep scenarios/sweep_file_plot_lines_unknown.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [1, 2]
  plot: {lines: [passed, zzz]}
