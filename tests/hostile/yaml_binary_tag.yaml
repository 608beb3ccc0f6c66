# binary where a number belongs
# expect: exit2
name: yaml_binary_tag
stop_time: !!binary aGVsbG8=
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
