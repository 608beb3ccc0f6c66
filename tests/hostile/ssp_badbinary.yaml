# export-ssp of a scenario whose FMU binary is broken (the broken FMU was packed)
# expect: exit2
# args: export-ssp ssp_badbinary
name: ssp_badbinary
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/badbinary.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
