name: dip_anfis_paper_range_p23
description: "DIP working range: the ANFIS with the paper's gains from (0.1 m, 0.15 rad, -0.23 rad), payload R(3)."
paper: "seed 000 (double inverted pendulum with payload), Section 4"
stop_time: 6
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.432, unit: kg}}
    start: {y: {value: 0.1, unit: m}, theta: {value: 0.15, unit: rad}, phi: {value: -0.23, unit: rad}}
  ctrl: {fmu: dip_payload_anfis_paper, interface: model-exchange}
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
  - {metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: false,
     claim: "the paper's gains extend the working range by about 0.04 rad, not 0.08: the ANFIS falls from phi0 = -0.23 rad",
     paper: "working range of the LQR (and the ANFIS trained from it): initial link angles up to 0.15 rad, the edge of the training set (section 3.2, Fig. 7); the tuned ANFIS extends it by 0.04 rad to 0.19 rad (26 %, section 5)"}
  - {metric: event_count, signal: plant.end_stop_count, above: 0,
     check: "as the pendulum falls the cart runs into the rail end stops: a state event"}
