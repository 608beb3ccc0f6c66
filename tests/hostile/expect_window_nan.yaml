# NaN window
# expect: exit2
name: expect_window_nan
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", window: [.nan, 1], below: 1, fit: "hostile corpus"}
