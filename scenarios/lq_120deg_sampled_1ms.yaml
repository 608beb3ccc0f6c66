name: lq_120deg_sampled_1ms
description: "Coaxial LQ gains sampled at 1 ms (zero-order hold, CS controller): unstable, unlike the continuous loop."
paper: "seed 002 (coaxial two-wheel robot with arm), wheel-speed pulse experiment, Figs. 9-11"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-3                 # every sample: the loop diverges within 10 ms of the step
components:
  plant: {fmu: coaxial_arm, interface: model-exchange}
  ctrl:  {fmu: coaxial_arm_lq, interface: co-simulation, step: 1.0e-3}   # sampled law, period 1 ms
solver: {method: cvode-bdf, rtol: 1.0e-6, atol: 1.0e-8}   # stiff: LQ pole near -23 000 rad/s
signals:
  wheel_speed_ref: {pulse: {low: 0, high: 120, start: 2, stop: 7}, unit: deg/s}
  tip_ref: {constant: 0, unit: deg}
connections:
  - plant.x -> ctrl.x
  - tip_ref -> ctrl.r[1]            # r[1]: arm-tip (body 3) absolute angle
  - wheel_speed_ref -> ctrl.r[2]    # r[2]: wheel speed
  - ctrl.u -> plant.u
record: [plant.x, plant.theta_tip, plant.phi_dot, ctrl.u, wheel_speed_ref]
plots:
  - {title: "wheel speed and its reference", signals: [plant.phi_dot, wheel_speed_ref], unit: deg/s}
  - {title: "body angles theta1, theta1+theta2, theta1+theta2+theta3", signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], unit: deg}
  - {title: "inputs u_p2, u_p3, u_c", signals: [ctrl.u]}
# the loop diverges until the solver gives up (about t = 2 s): that is the result shown
ending: diverges
expect:
  - {metric: balanced, signals: ["plant.x[1]", "plant.x[3]"], is: false,
     check: "our analysis (docs/reproduction.md, seed 002): the continuous LQ gains through a 1 ms zero-order hold are unstable (spectral radius > 1); the paper ran a continuous loop"}
