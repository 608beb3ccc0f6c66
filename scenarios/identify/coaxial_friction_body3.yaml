name: coaxial_friction_body3
description: "Seed 002 friction identification, experiment 3 (eq. 16): a square-wave input to the body3 motor (+-0.006 for 2 s each), the other motors fixed."
paper: "seed 002 (coaxial two-wheel robot with arm), Section 4, eq. (16), Fig. 6"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {fmu: coaxial_friction, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
signals:
  drive: {square: {low: -0.006, high: 0.006, period: 4, start: 1}}
connections:
  - drive -> plant.u[2]
record: [plant.theta3, drive]
