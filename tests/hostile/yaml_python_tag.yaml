# a Python object tag (safe loader refuses)
# expect: exit2
name: !!python/object/apply:os.system [touch canary]
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
