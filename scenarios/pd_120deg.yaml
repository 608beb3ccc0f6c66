name: pd_120deg
description: "Coaxial robot, PD tracks a 120 deg/s wheel-speed pulse (2-7 s)."
paper: "seed 002 (coaxial two-wheel robot with arm), wheel-speed pulse experiment, Figs. 9-11"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant: {fmu: coaxial_arm, interface: model-exchange}
  ctrl:  {fmu: coaxial_arm_pd, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-6, atol: 1.0e-8}   # stiff: LQ pole near -23 000 rad/s
signals:
  wheel_speed_ref: {pulse: {low: 0, high: 120, start: 2, stop: 7}, unit: deg/s}
  tip_ref: {constant: 0, unit: deg}
connections:
  - plant.x -> ctrl.x
  - tip_ref -> ctrl.r[1]            # r[1]: arm-tip (body 3) absolute angle
  - wheel_speed_ref -> ctrl.r[2]    # r[2]: wheel speed
  - ctrl.u -> plant.u
record: [plant.x, plant.theta_tip, plant.tip_height, plant.phi_dot, ctrl.u, wheel_speed_ref]
plots:
  - {title: "wheel speed and its reference", signals: [plant.phi_dot, wheel_speed_ref], unit: deg/s}
  - {title: "body angles theta1, theta1+theta2, theta1+theta2+theta3", signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], unit: deg}
  - {title: "inputs u_p2, u_p3, u_c", signals: [ctrl.u]}
expect:
  - {metric: max_abs, signal: plant.theta_tip, below: 1.0, unit: deg,
     claim: "body 3 (the arm tip) stays at 0 deg throughout (within 1 deg)", paper: "Body 3 maintains 0 deg (Fig. 10)"}
  - {metric: reach_time, signal: plant.phi_dot, window: [2, 7], reference: 120, unit: deg/s, about: 1.0, tol: 0.2,
     fit: "PD: the wheel speed first reaches 120 deg/s about 1 s after the step (the wheel gains were fitted to this)", paper: "the target value is reached after 1 s (Fig. 10)"}
  - {metric: settling_time, signal: plant.phi_dot, window: [2, 7], reference: 120, unit: deg/s, band: 2%, about: 2.5, tol: 0.25,
     fit: "PD: the wheel speed is steady (2 % band) about 2.5 s after the step (the wheel gains were fitted to this)", paper: "and is stable after 2.5 s (Fig. 10)",
     known_disagreement: "the PD wheel gains were fitted on the linearised 3 deg/s step (reach 1.04 s, steady 2.50 s); at 120 deg/s the nonlinear run reaches the set-point in 1.05 s but leaves the 2 % band for the last time at 3.16 s (0.92 s at 5 %): the slow mode of the body swing feeds back into the wheel speed more at the large speed"}
  - {metric: overshoot, signal: plant.phi_dot, window: [2, 7], reference: 120, unit: deg/s, above: 1.0,
     fit: "PD overshoots the wheel speed (by more than 1 %, visibly; implied by the fitted reach and settling times)", paper: "PD control has overshoot (Fig. 10)"}
