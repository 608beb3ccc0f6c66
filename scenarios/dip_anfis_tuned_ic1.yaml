name: dip_anfis_tuned_ic1
description: "DIP, anfis_tuned from (y, theta, phi) = (0.1 m, 0.1 rad, -0.1 rad), payload R(3)."
paper: "seed 000 (double inverted pendulum with payload), Section 4"
stop_time: 6
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.432, unit: kg}}
    start: {y: {value: 0.1, unit: m}, theta: {value: 0.1, unit: rad}, phi: {value: -0.1, unit: rad}}
  ctrl: {fmu: dip_payload_anfis_tuned, interface: model-exchange}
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
     fit: "our GA-tuned ANFIS balances from (0.1, 0.1, -0.1) (a nominal state of the GA's cost)"}
  - {metric: settling_time, signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 2.5, tol: 0.5,
     fit: "our GA-tuned ANFIS settles in about 2.5 s (its GA cost runs from this state)",
     paper: "2.5 s (section 5)",
     known_disagreement: "our GA-tuned ANFIS (the paper's full GA: 1000 generations x 2 x 25, cost F on the two nominal states only; Ke 1.105, Kec 0.559, Ku 2.0 on its bound, against the paper's 1.0228, 1.1048, 1.1066) enters the 2 % band for good only at 5.98 s with the cart (within the run's last 10 %, so not counted as settled: inf), link 1 in 4.88 s and link 2 in 4.89 s (2 % band; 5.06 / 4.65 / 3.03 s at 5 %): F sums squared errors only, so the GA trades a slow, lightly damped return (low Kec) for small early errors. The paper's own gains settle in 3.37 s (dip_anfis_paper_ic1)"}
  - {metric: event_count, signal: plant.end_stop_count, equals: 0,
     check: "the cart never hits the rail end stops"}
