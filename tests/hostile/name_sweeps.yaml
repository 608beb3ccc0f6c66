# name sweeps would be a run folder inside the sweeps' namespace (results/sweeps/)
# expect: exit2
name: sweeps
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
