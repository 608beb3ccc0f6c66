# 49000 s at 1 ms: refused before allocating gigabytes
# expect: exit2
name: limit_memory
stop_time: 49000
step: 1.0e-3
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
