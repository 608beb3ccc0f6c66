# The figures of seed 001 (three-link rigid manipulator, modified PID): per joint, the
# response with its set-point, and the error (set-point - response) beneath.
paper: "seed 001"
title: "Three-link rigid manipulator: modified PID"
figures:
  - name: fig02_link1_free
    title: "Fig. 2: state versus time for the first link, free response (no torque)"
    runs: {free response: trlm_free}
    panels:
      - {title: "theta1", signal: "plant.x[1]", unit: deg, quantity: theta1}
      - {title: "theta1 rate", signal: "plant.x[2]", unit: deg/s, quantity: rate of theta1}

  - name: fig03_link2_free
    title: "Fig. 3: state versus time for the second link, free response (no torque)"
    runs: {free response: trlm_free}
    panels:
      - {title: "theta2", signal: "plant.x[3]", unit: deg, quantity: theta2}
      - {title: "theta2 rate", signal: "plant.x[4]", unit: deg/s, quantity: rate of theta2}

  - name: fig04_link3_free
    title: "Fig. 4: state versus time for the third link, free response (no torque)"
    runs: {free response: trlm_free}
    panels:
      - {title: "theta3", signal: "plant.x[5]", unit: deg, quantity: theta3}
      - {title: "theta3 rate", signal: "plant.x[6]", unit: deg/s, quantity: rate of theta3}

  - name: fig05_theta1_step
    title: "Fig. 5: theta1 of mass M1, step from (45, 90, -90) deg to (90, 30, 30) deg"
    runs: {modified PID: trlm_pid_step}
    panels:
      - {title: "(a) the time response of theta1", signal: "plant.x[1]", setpoint: "setpoint[1]", unit: deg, quantity: theta1}
      - {title: "(b) the error of theta1", signal: "plant.x[1]", setpoint: "setpoint[1]", error: true, unit: deg, quantity: error of theta1}

  - name: fig06_theta2_step
    title: "Fig. 6: theta2 of mass M2, step from (45, 90, -90) deg to (90, 30, 30) deg"
    runs: {modified PID: trlm_pid_step}
    panels:
      - {title: "(a) the time response of theta2", signal: "plant.x[3]", setpoint: "setpoint[2]", unit: deg, quantity: theta2}
      - {title: "(b) the error of theta2", signal: "plant.x[3]", setpoint: "setpoint[2]", error: true, unit: deg, quantity: error of theta2}

  - name: fig07_theta3_step
    title: "Fig. 7: theta3 of mass M3, step from (45, 90, -90) deg to (90, 30, 30) deg"
    runs: {modified PID: trlm_pid_step}
    panels:
      - {title: "(a) the time response of theta3", signal: "plant.x[5]", setpoint: "setpoint[3]", unit: deg, quantity: theta3}
      - {title: "(b) the error of theta3", signal: "plant.x[5]", setpoint: "setpoint[3]", error: true, unit: deg, quantity: error of theta3}

  - name: fig08_theta1_multistep
    title: "Fig. 8: theta1 of mass M1, multi-step set-points"
    runs: {modified PID: trlm_pid_multistep}
    panels:
      - {title: "(a) the time response of theta1", signal: "plant.x[1]", setpoint: "setpoint[1]", unit: deg, quantity: theta1}
      - {title: "(b) the error of theta1", signal: "plant.x[1]", setpoint: "setpoint[1]", error: true, unit: deg, quantity: error of theta1}

  - name: fig09_theta2_multistep
    title: "Fig. 9: theta2 of mass M2, multi-step set-points"
    runs: {modified PID: trlm_pid_multistep}
    panels:
      - {title: "(a) the time response of theta2", signal: "plant.x[3]", setpoint: "setpoint[2]", unit: deg, quantity: theta2}
      - {title: "(b) the error of theta2", signal: "plant.x[3]", setpoint: "setpoint[2]", error: true, unit: deg, quantity: error of theta2}

  - name: fig10_theta3_multistep
    title: "Fig. 10: theta3 of mass M3, multi-step set-points"
    runs: {modified PID: trlm_pid_multistep}
    panels:
      - {title: "(a) the time response of theta3", signal: "plant.x[5]", setpoint: "setpoint[3]", unit: deg, quantity: theta3}
      - {title: "(b) the error of theta3", signal: "plant.x[5]", setpoint: "setpoint[3]", error: true, unit: deg, quantity: error of theta3}
