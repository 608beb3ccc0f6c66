name: dip_anfis_paper_R1
description: "DIP load variation: ANFIS with the paper's gains from (0.1 m, 0.05 rad, -0.08 rad) with payload R(1), m3 = 0.09274 kg."
paper: "seed 000 (double inverted pendulum with payload), Section 4"
stop_time: 6
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.09274, unit: kg}}
    start: {y: {value: 0.1, unit: m}, theta: {value: 0.05, unit: rad}, phi: {value: -0.08, unit: rad}}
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
  - {metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true,
     claim: "the ANFIS with the paper's gains balances at R(1)",
     paper: "the fuzzy controller balances at every R, R(5) included (Fig. 10)"}
  - {metric: event_count, signal: plant.end_stop_count, equals: 0,
     check: "the cart never hits the rail end stops"}
