# the scenario the sweep cases vary (copied into the layout as scenarios/lag_loop.yaml; not a case)
name: lag_loop
stop_time: 1.0
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu, interface: model-exchange}
  ctrl: {fmu: fmus/gain.fmu, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-10, atol: 1.0e-12}
signals:
  r: {step: {at: 0.5, before: 0, after: 0.0}, unit: rad}
connections:
  - plant.x -> ctrl.x
  - r -> ctrl.r[1]
  - ctrl.u -> plant.u
record: [plant.x]
expect:
  - {metric: final_value, signal: "plant.x[1]", below: 0.5, claim: "decays below 0.5"}
