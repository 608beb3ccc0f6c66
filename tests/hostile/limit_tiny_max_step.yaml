# the solver stops at ~5e-8 s: must FAIL, not PASS
# expect: verdict
name: limit_tiny_max_step
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
solver: {max_step: 1.0e-12}
expect:
  - {metric: balanced, signals: ["plant.x[1]"], is: false, fit: "hostile corpus"}
