# Seed 000's working range, as a map: LQR against the three ANFIS gain sets (unit, the
# paper's, our GA's) from every initial (theta, phi) of a grid (cart at 0.1 m, payload R(3));
# colour = settling time of both link angles (0.01 rad band), grey crosses = not balanced.
#   python -m cosim sweep dip_working_range        (or: make sweeps)
#   -> results/sweeps/dip_working_range/dip_working_range.{csv,parquet,png}
sweep:
  name: dip_working_range
  description: "DIP working range: settling time from initial (theta, phi)"
  scenarios: [dip_lqr_ic1, dip_anfis_ic1, dip_anfis_paper_ic1, dip_anfis_tuned_ic1]
  vary:
    plant.theta: "0:0.3:13 rad"
    plant.phi: "-0.3:0:13 rad"
  expect:
    - {name: balanced, metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true,
       claim: "balances from this initial state (working-range map)"}
    - {name: settling time, metric: settling_time, signals: ["plant.x[2]", "plant.x[3]"],
       reference: 0, band: 0.01, below: 6.0,
       claim: "both link angles settle within 0.01 rad before the end of the run"}
  plot: {color: settling time, mark: balanced}
