# a modelDescription GUID the binary does not know
# expect: exit2|runfail
name: fmu_guid
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/guid.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
