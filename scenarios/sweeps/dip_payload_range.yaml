# Seed 000's payload study, continuous: the payload mass m3 from 0 to 1.2 kg (R(1)..R(5) are
# five points of it) under LQR and the two ANFIS controllers, from (0.1 m, 0.1, -0.1 rad).
#   python -m cosim sweep dip_payload_range        (or: make sweeps)
#   -> results/sweeps/dip_payload_range/dip_payload_range.{csv,parquet,png}
sweep:
  name: dip_payload_range
  description: "DIP payload sweep m3 = 0..1.2 kg from (0.1 m, 0.1 rad, -0.1 rad)"
  scenarios: [dip_lqr_ic1, dip_anfis_ic1, dip_anfis_tuned_ic1]
  vary:
    plant.m3: {values: "0:1.2:25", unit: kg}
  expect:
    - {name: balanced, metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true,
       claim: "balances with this payload"}
    - {name: settling time, metric: settling_time, signals: ["plant.x[2]", "plant.x[3]"],
       reference: 0, band: 0.01, below: 6.0,
       claim: "both link angles settle within 0.01 rad before the end of the run"}
    - {name: "max |phi| [rad]", metric: max_abs, signal: "plant.x[3]", below: 0.5,
       claim: "the upper link stays within 0.5 rad"}
    # after the first 0.1 s: at t = 0 the force is the kick -K x0 of the initial state,
    # the same for every payload (the panel was flat); later it is the payload's own
    - {name: "max |f| after 0.1 s [N]", metric: max_abs, signal: "ctrl.u[1]", window: [0.1, 6],
       below: 1000.0, claim: "the cart force stays below 1 kN once the initial kick is over"}
  plot: {mark: balanced, lines: [settling time, "max |phi| [rad]", "max |f| after 0.1 s [N]"]}
