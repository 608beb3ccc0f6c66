# record_step not k*step
# expect: exit2
name: limit_record_step
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
record_step: 0.015
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
