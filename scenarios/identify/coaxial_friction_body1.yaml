name: coaxial_friction_body1
description: "Seed 002 friction identification, experiment 1 (eq. 14): body 1 released from 35 deg, the other motors fixed."
paper: "seed 002 (coaxial two-wheel robot with arm), Section 4, eq. (14), Fig. 4"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2
components:
  plant:
    fmu: coaxial_friction
    interface: model-exchange
    start: {theta1: {value: 35, unit: deg}}
solver: {method: cvode-bdf, rtol: 1.0e-8, atol: 1.0e-10}
record: [plant.theta1]
