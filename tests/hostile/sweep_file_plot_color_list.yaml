# plot color: a list
# expect: exit2
# args: sweep scenarios/sweep_file_plot_color_list.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: [1, 2]
  plot: {color: [a]}
