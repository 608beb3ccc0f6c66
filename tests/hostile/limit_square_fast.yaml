# a 1 ms square over 1 s: 2000 breakpoints, each a time event (bisected, not a set per call)
# expect: verdict
name: limit_square_fast
stop_time: 1
step: 0.001
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u", "s -> ctrl.r[1]"]
record: [plant.x, ctrl.u]
signals:
  s: {square: {period: 1.0e-3}}
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
