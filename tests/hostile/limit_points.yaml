# a billion communication points
# expect: exit2
name: limit_points
stop_time: 1
step: 1.0e-9
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
