# Seed 000's working range along the paper's own line: from (0.1 m, 0.15 rad, -phi0) at R(3),
# how far phi0 can go before each controller stops balancing. The report's working-range row
# reads this table (the largest |phi0| up to which every point balances); it runs nothing.
#   cosim sweep dip_phi0_range        (or: make sweeps; make report runs it when missing)
#   -> results/sweeps/dip_phi0_range/dip_phi0_range.{csv,parquet,png}
sweep:
  name: dip_phi0_range
  description: "DIP working range: largest balanced |phi0| from (0.1 m, 0.15 rad, -phi0), R(3)"
  scenarios: [dip_lqr_ic1, dip_anfis_ic1, dip_anfis_paper_ic1, dip_anfis_tuned_ic1]
  vary:
    plant.theta: "0.15 rad"
    plant.phi: "-0.40:-0.10:301 rad"
  expect:
    # upright throughout (both links within 45 deg) and within 3 deg over the last 10 % of 6 s
    - {name: balanced, metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true,
       limit: 0.7853981633974483, tol: 0.05235987755982988,
       claim: "balances from (0.1 m, 0.15 rad, -phi0) (seed 000 working range)"}
  plot: {mark: balanced}
