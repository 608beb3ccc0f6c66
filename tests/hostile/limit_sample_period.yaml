# Ts = 1e-12 on a sampled controller: refused by its bound (> 0) or run-time cap
# expect: exit2
name: limit_sample_period
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/sampled_pi.fmu, interface: co-simulation, parameters: {Ts: 1.0e-12}}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
