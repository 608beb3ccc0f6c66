name: dip_balance
description: "The cart double inverted pendulum as a Gymnasium environment: push the cart, keep both links up."
stop_time: 5
step: 1.0e-2
components:
  plant:
    fmu: dip_payload
    interface: model-exchange
    parameters: {m3: {value: 0.432, unit: kg}}
    start: {y: {value: 0.05, unit: m}, theta: {value: 0.05, unit: rad}, phi: {value: -0.05, unit: rad}}
solver: {method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}
record: [plant.x, plant.u]
gym:
  step: 1.0e-2                          # one env step = 10 ms of simulation
  observations: [plant.x]               # y, theta, phi and their rates (m, rad, m/s, rad/s)
  actions:
    - {name: "plant.u[1]", low: -100, high: 100}       # force on the cart, N
  reward:                               # -dt * sum(w * value^2) per step
    quadratic: {"plant.x[1]": 1, "plant.x[2]": 10, "plant.x[3]": 10, "plant.u[1]": 1.0e-4}
  terminate: {"plant.x[2]": 0.5, "plant.x[3]": 0.5}   # |angle| above 0.5 rad: fallen
