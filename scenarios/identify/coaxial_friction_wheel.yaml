name: coaxial_friction_wheel
description: "Seed 002 friction identification, experiment 4 (eq. 17): a square-wave input to the wheel motor (+-0.05 for 2 s each), bodies 2 and 3 fixed."
paper: "seed 002 (coaxial two-wheel robot with arm), Section 4, eq. (17), Fig. 7"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2
components:
  plant: {fmu: coaxial_friction, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
signals:
  drive: {square: {low: -0.05, high: 0.05, period: 4, start: 1}}
connections:
  - drive -> plant.u[3]
record: [plant.phi, drive]
