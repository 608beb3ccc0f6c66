name: lqi_payload_change
description: "Coaxial robot, continuous LQI at 120 deg/s; a 0.3 kg payload is put on the tray at t = 5 s"
paper: "seed 002 (coaxial two-wheel robot with arm), wheel-speed pulse experiment, Figs. 9-11"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant: {fmu: coaxial_arm, interface: model-exchange}
  ctrl:  {fmu: coaxial_arm_lqi, interface: model-exchange}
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
expect:
  # the paper has no payload experiment on this robot: these are our claims, checked
  - {metric: max_abs, signal: plant.theta_tip, below: 1.0, unit: deg,
     check: "body 3 (the arm tip) stays level throughout, payload change included"}
  - {metric: steady_state_error, signal: plant.phi_dot, window: [2, 5], reference: 120, unit: deg/s, below: 2.4,
     check: "3 s after the speed step the wheel speed is within 2 % of its set-point"}
  - {metric: steady_state_error, signal: plant.phi_dot, window: [5, 7], reference: 120, unit: deg/s, below: 2.4,
     check: "2 s after a 0.3 kg payload is placed the wheel speed is back within 2 % (the integrator)"}
  - {metric: max_abs, signal: "plant.x[1]", window: [5, 7], below: 5.0, unit: deg,
     check: "body 1 sways less than 5 deg when the payload is placed"}
events:
  - {at: 5.0, set: {plant.m_tray: {value: 0.3, unit: kg}}, note: "payload placed on the tray"}
