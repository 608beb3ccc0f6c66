# aliases expanding to ten million values
# expect: exit2
name: yaml_bomb_in_signal
stop_time: 1
step: 0.01
components:
  plant: {fmu: fmus/lag.fmu}
  ctrl: {fmu: fmus/gain.fmu}
connections: ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]
record: [plant.x, ctrl.u]
x: &x [[0, 0], [1, 1]]
y: &y [*x, *x, *x, *x, *x, *x, *x, *x, *x, *x]
z: &z [*y, *y, *y, *y, *y, *y, *y, *y, *y, *y]
w: &w [*z, *z, *z, *z, *z, *z, *z, *z, *z, *z]
v: &v [*w, *w, *w, *w, *w, *w, *w, *w, *w, *w]
u: &u [*v, *v, *v, *v, *v, *v, *v, *v, *v, *v]
t: [*u, *u, *u, *u, *u, *u, *u, *u, *u, *u]
expect:
  - {metric: max_abs, signal: "plant.x[1]", below: 10, fit: "hostile corpus"}
