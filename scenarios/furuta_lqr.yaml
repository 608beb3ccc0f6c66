name: furuta_lqr
description: "Furuta pendulum (models/furuta.py, built from multibody components), LQR catches the pendulum from 10 deg off upright."
stop_time: 5
step: 1.0e-3
record_step: 1.0e-2
components:
  plant:
    fmu: furuta
    interface: model-exchange
    start: {pendulum: {value: 10, unit: deg}}
  ctrl: {fmu: furuta_lqr, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
signals:
  arm_ref: {constant: 0, unit: rad}
connections:
  - plant.x -> ctrl.x
  - arm_ref -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u, plant.tip_z]
plots:
  - {title: "arm and pendulum angles", signals: ["plant.x[1]", "plant.x[2]"], unit: deg}
  - {title: "motor voltage", signals: [ctrl.u], unit: V}
# No paper behind this plant: these are targets of our own design (fit:), never counted as
# reproduced claims.
expect:
  - {metric: balanced, signals: ["plant.x[2]"], is: true, limit: 0.35, tol: 0.002,
     fit: "the LQR holds the pendulum within 20 deg and brings it upright (our design target)"}
  - {metric: settling_time, signals: ["plant.x[2]"], reference: 0, band: 2%, below: 2.0,
     fit: "the pendulum angle settles within 2 s (2 % band; our design target)"}
  - {metric: max_abs, signal: ctrl.u, below: 10.0,
     fit: "the voltage stays within the motor's +-10 V"}
  - {metric: final_value, signal: "plant.x[1]", between: [-0.02, 0.02],
     fit: "the arm returns to its set-point (within 1 deg)"}
