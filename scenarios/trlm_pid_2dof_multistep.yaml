name: trlm_pid_2dof_multistep
description: "TRLM, the 2-DOF variant of the modified PID (set-point prefilter, not eq. 21): the multi-step sequence"
paper: "seed 001 (three-link rigid manipulator), Section 5, modified PID; Figs. 8-10; the paper gives the sequence only in its figures, this one is ours"
stop_time: 15
step: 1.0e-3
record_step: 1.0e-2
components:
  plant:
    fmu: trlm
    interface: model-exchange
    start: {th1: {value: 45, unit: deg}, th2: {value: 90, unit: deg}, th3: {value: -90, unit: deg}}
  ctrl:
    fmu: trlm_pid_2dof
    interface: model-exchange
    # the set-point prefilter starts where the arm starts (bumpless start)
    start: {"x_ref[1]": {value: 45, unit: deg}, "x_ref[2]": {value: 90, unit: deg}, "x_ref[3]": {value: -90, unit: deg}}
solver: {method: cvode-bdf, rtol: 1.0e-7, atol: 1.0e-9}
signals:
  setpoint: {table: {file: tables/trlm_multistep.csv, interpolation: hold}, unit: deg}
connections:
  - plant.x -> ctrl.x
  - setpoint -> ctrl.r          # r[1..3]: set-points of th1, th2, th3
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u, setpoint]
plots:
  - {title: "joint angles and set-points", signals: ["plant.x[1]", "plant.x[3]", "plant.x[5]", setpoint], unit: deg}
  - {title: "joint torques", signals: [ctrl.u], unit: N.m}
expect:
  # set-points held from 0 s: (90, 30, 30) deg
  - {metric: rise_time, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, about: 0.6, tol: 0.15,
     fit: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, about: 0.2, tol: 0.1,
     fit: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, below: 0.1,
     fit: "th1 ends within 0.1 deg of 90 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, about: 0.6, tol: 0.15,
     fit: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, about: 0.2, tol: 0.1,
     fit: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, below: 0.1,
     fit: "th2 ends within 0.1 deg of 30 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, about: 0.6, tol: 0.15,
     fit: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, about: 0.1, tol: 0.1,
     fit: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, below: 0.1,
     fit: "th3 ends within 0.1 deg of 30 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  # set-points held from 5 s: (60, 60, 0) deg
  - {metric: rise_time, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, about: 0.6, tol: 0.15,
     fit: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, about: 0.2, tol: 0.1,
     fit: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, below: 0.1,
     fit: "th1 ends within 0.1 deg of 60 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, about: 0.6, tol: 0.15,
     fit: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, about: 0.2, tol: 0.1,
     fit: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, below: 0.1,
     fit: "th2 ends within 0.1 deg of 60 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, about: 0.6, tol: 0.15,
     fit: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, about: 0.1, tol: 0.1,
     fit: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, below: 0.1,
     fit: "th3 ends within 0.1 deg of 0 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  # set-points held from 10 s: (100, 20, 40) deg
  - {metric: rise_time, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, about: 0.6, tol: 0.15,
     fit: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, about: 0.2, tol: 0.1,
     fit: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, below: 0.1,
     fit: "th1 ends within 0.1 deg of 100 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, about: 0.6, tol: 0.15,
     fit: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, about: 0.2, tol: 0.1,
     fit: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "the 2-DOF variant overshoots by at most 0.005 %, not the paper's 0.2 %: its DE cost penalised any overshoot above 0.1 % and nothing rewards a small one; its 0.6 s rise is what the cost targeted (a fit)"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, below: 0.1,
     fit: "th2 ends within 0.1 deg of 20 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, about: 0.6, tol: 0.15,
     fit: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, about: 0.1, tol: 0.1,
     fit: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, below: 0.1,
     fit: "th3 ends within 0.1 deg of 40 deg", paper: "with almost no steady state error (Figs. 8-10)"}
