# zero period
# expect: exit2
name: signal_zero_period
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "s -> ctrl.r[1]"]
record: [plant.x, ctrl.u]
signals:
  s: {square: {period: 0}}
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
