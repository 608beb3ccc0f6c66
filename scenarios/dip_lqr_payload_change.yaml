name: dip_lqr_payload_change
description: "DIP, LQR; the payload grows from R(3) to R(4) at t = 3 s (tunable m3 set in event mode)."
paper: "seed 000 (double inverted pendulum with payload), Section 4"
stop_time: 6
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.432, unit: kg}}
    start: {y: {value: 0.1, unit: m}, theta: {value: 0.05, unit: rad}, phi: {value: -0.08, unit: rad}}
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
  - {metric: balanced, signals: ["plant.x[2]", "plant.x[3]"], is: true, check: "LQR keeps the pendulum balanced through a payload change R(3) -> R(4)"}
  - {metric: event_count, signal: plant.end_stop_count, equals: 0, check: "no end-stop hit"}
events:
  - {at: 3.0, set: {plant.m3: {value: 0.6865, unit: kg}}, note: "payload R(4) placed on the tip"}
