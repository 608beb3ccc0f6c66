name: dip_lqr_ic2
description: "DIP, lqr from (0.1 m, 0.15 rad, -0.15 rad), payload R(3)."
paper: "seed 000 (double inverted pendulum with payload), Section 4"
stop_time: 6
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.432, unit: kg}}
    start: {y: {value: 0.1, unit: m}, theta: {value: 0.15, unit: rad}, phi: {value: -0.15, unit: rad}}
  ctrl: {fmu: dip_payload_lqr, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}
signals:
  cart_ref: {constant: 0, unit: m}
connections:
  - plant.x -> ctrl.x
  - cart_ref -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u, plant.end_stop_count]
plots:
  - {title: "cart position y", signals: ["plant.x[1]"], unit: m}
  - {title: "link angles theta, phi", signals: ["plant.x[2]", "plant.x[3]"], unit: deg}
  - {title: "force f on the cart", signals: [ctrl.u], unit: N}
expect:
  - {metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true,
     claim: "the LQR balances from (0.1, 0.15, -0.15)",
     paper: "balances (Fig. 7)"}
  - {metric: settling_time, signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 2.5, tol: 0.5,
     claim: "the LQR settles in about 2.5 s",
     paper: "settling 2.5 s for the cart position and the links' angles (section 4.1; 2 % band, +-20 %)"}
  - {metric: event_count, signal: plant.end_stop_count, equals: 0,
     check: "the cart never hits the rail end stops"}
