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

  # Section 4's friction identification (eqs. 14-17), one figure per experiment as the paper
  # has them; `make identify` fits Cp1, Cp2, Cp3 and Cc to SYNTHETIC data (the paper's measured
  # curves are not available), so these check the identification, not the paper's robot.
  - name: fig04_body1_friction
    title: "Fig. 4: body 1, simulation and experiment (released from 35 deg, other motors fixed)"
    identification: {fit: seed002_friction, experiment: coaxial_friction_body1, signal: plant.theta1, unit: deg}
    paper_values: {plant.Cp1: 0.045}

  - name: fig05_body2_friction
    title: "Fig. 5: body 2, simulation and experiment (driven, other motors fixed)"
    identification: {fit: seed002_friction, experiment: coaxial_friction_body2, signal: plant.theta2, unit: deg}
    paper_values: {plant.Cp2: 0.004}

  - name: fig06_body3_friction
    title: "Fig. 6: body 3, simulation and experiment (driven, other motors fixed)"
    identification: {fit: seed002_friction, experiment: coaxial_friction_body3, signal: plant.theta3, unit: deg}
    paper_values: {plant.Cp3: 0.004}

  - name: fig07_wheel_friction
    title: "Fig. 7: wheel, simulation and experiment (driven, other motors fixed)"
    identification: {fit: seed002_friction, experiment: coaxial_friction_wheel, signal: plant.phi, unit: deg}
    paper_values: {plant.Cc: 0.430}
