# reference: unknown var
# expect: exit2
name: expect_ref_unknown_var
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: settling_time, signal: "plant.x[1]", reference: ctrl.nosuch, below: 1, fit: "hostile corpus"}
