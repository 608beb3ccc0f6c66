name: coaxial_friction_body2
description: "Seed 002 friction identification, experiment 2 (eq. 15): a square-wave input to the body2 motor (+-0.04 for 2 s each), the other motors fixed."
paper: "seed 002 (coaxial two-wheel robot with arm), Section 4, eq. (15), Fig. 5"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {fmu: coaxial_friction, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
signals:
  drive: {square: {low: -0.04, high: 0.04, period: 4, start: 1}}
connections:
  - drive -> plant.u[1]
record: [plant.theta2, drive]
