# a vector reference, element by element
# expect: verdict
name: expect_ref_vector
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: steady_state_error, signal: plant.x, reference: ctrl.u, below: 100, fit: "hostile corpus"}
