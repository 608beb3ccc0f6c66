# inf step
# expect: exit2
name: yaml_inf_step
stop_time: 1
step: .inf
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
