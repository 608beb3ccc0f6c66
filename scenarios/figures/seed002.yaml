# The figures of seed 002 (coaxial two-wheel robot with a 2-DOF arm): from top to bottom
# body 3 (the arm tip), body 2, body 1 and the wheel speed, the controllers overlaid.
paper: "seed 002"
title: "Coaxial two-wheel robot with a 2-DOF arm: LQ, PD and LQI"
figures:
  - name: fig09_lq_3deg
    title: "Fig. 9: the proposed model (LQ), 3 deg/s wheel-speed pulse (2-7 s)"
    runs: {LQ: lq_3deg}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}

  - name: pd_vs_lq_3deg
    title: "PD and LQ at 3 deg/s (our run; the paper's Fig. 10 is at 120 deg/s)"
    runs: {PD: pd_3deg, LQ: lq_3deg}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}

  - name: fig10_pd_vs_lq_120deg
    title: "Fig. 10: PD and LQ, 120 deg/s wheel-speed pulse"
    runs: {PD: pd_120deg, LQ: lq_120deg}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}

  - name: fig11_lq_vs_lqi
    title: "Fig. 11: LQ and LQI, 120 deg/s wheel-speed pulse"
    runs: {LQ: lq_120deg, LQI: lqi_120deg}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}

  - name: lq_vs_lqi_3deg
    title: "LQ and LQI at 3 deg/s (our run; the paper's Fig. 11 is at 120 deg/s)"
    runs: {LQ: lq_3deg, LQI: lqi_3deg}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}

  - name: lq_sampled_1ms
    title: "Our check: LQ gains sampled at 1 ms (ZOH) against the continuous LQ and the LQ designed for 1 ms"
    runs: {continuous LQ: lq_120deg, LQ sampled at 1 ms: lq_120deg_sampled_1ms, LQ designed for 1 ms: lq_120deg_d1ms}
    panels:
      - {title: "body 3 (arm tip), theta1 + theta2 + theta3", signal: plant.theta_tip, unit: deg, quantity: body 3 angle}
      - {title: "body 2, theta1 + theta2", signal: "plant.x[2]", unit: deg, quantity: body 2 angle}
      - {title: "body 1, theta1", signal: "plant.x[1]", unit: deg, quantity: body 1 angle}
      - {title: "wheel speed", signal: plant.phi_dot, setpoint: wheel_speed_ref, unit: deg/s, quantity: wheel speed}
