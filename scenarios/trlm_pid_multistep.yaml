name: trlm_pid_multistep
description: "TRLM, modified PID: multi-step set-point sequence (scenarios/tables/trlm_multistep.csv)"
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
    fmu: trlm_pid
    interface: model-exchange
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
  # set-points held from 0 s: (90, 30, 30) deg. These 5 s are the DE's own tuning run (same
  # start, same step; controllers/designs/trlm_pid.yaml, saw:): fits, not claims
  - {metric: rise_time, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, about: 0.6, tol: 0.15,
     fit: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, about: 0.2, tol: 0.1,
     fit: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, below: 0.1,
     fit: "th1 ends within 0.1 deg of 90 deg", paper: "with almost no steady state error (Figs. 8-10)",
     known_disagreement: "th1 is still 0.27-0.57 deg off its set-point 5 s after each change (th2, th3 within 0.03 deg): our DE gave joint 1 a small integral gain (Ki = 43.6 against Kp = 83.7), so the gravity torque on the whole arm is removed slowly; ITAE over the 5 s step weighs this slow tail little"}
  - {metric: rise_time, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, about: 0.6, tol: 0.15,
     fit: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, about: 0.2, tol: 0.1,
     fit: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [0, 5], reference: 30, unit: deg, below: 0.1,
     fit: "th2 ends within 0.1 deg of 30 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, about: 0.6, tol: 0.15,
     fit: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 0 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, about: 0.1, tol: 0.1,
     fit: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [0, 5], reference: 30, unit: deg, below: 0.1,
     fit: "th3 ends within 0.1 deg of 30 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  # set-points held from 5 s: (60, 60, 0) deg
  - {metric: rise_time, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, about: 0.6, tol: 0.15,
     claim: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, about: 0.2, tol: 0.1,
     claim: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [5, 10], reference: 60, unit: deg, below: 0.1,
     claim: "th1 ends within 0.1 deg of 60 deg", paper: "with almost no steady state error (Figs. 8-10)",
     known_disagreement: "th1 is still 0.27-0.57 deg off its set-point 5 s after each change (th2, th3 within 0.03 deg): our DE gave joint 1 a small integral gain (Ki = 43.6 against Kp = 83.7), so the gravity torque on the whole arm is removed slowly; ITAE over the 5 s step weighs this slow tail little"}
  - {metric: rise_time, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, about: 0.6, tol: 0.15,
     claim: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, about: 0.2, tol: 0.1,
     claim: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [5, 10], reference: 60, unit: deg, below: 0.1,
     claim: "th2 ends within 0.1 deg of 60 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, about: 0.6, tol: 0.15,
     claim: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 5 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, about: 0.1, tol: 0.1,
     claim: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [5, 10], reference: 0, unit: deg, below: 0.1,
     claim: "th3 ends within 0.1 deg of 0 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  # set-points held from 10 s: (100, 20, 40) deg
  - {metric: rise_time, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, about: 0.6, tol: 0.15,
     claim: "th1 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)"}
  - {metric: overshoot, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, about: 0.2, tol: 0.1,
     claim: "th1 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [10, 15], reference: 100, unit: deg, below: 0.1,
     claim: "th1 ends within 0.1 deg of 100 deg", paper: "with almost no steady state error (Figs. 8-10)",
     known_disagreement: "th1 is still 0.27-0.57 deg off its set-point 5 s after each change (th2, th3 within 0.03 deg): our DE gave joint 1 a small integral gain (Ki = 43.6 against Kp = 83.7), so the gravity torque on the whole arm is removed slowly; ITAE over the 5 s step weighs this slow tail little"}
  - {metric: rise_time, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, about: 0.6, tol: 0.15,
     claim: "th2 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, about: 0.2, tol: 0.1,
     claim: "th2 overshoots by about 0.2 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[3]", window: [10, 15], reference: 20, unit: deg, below: 0.1,
     claim: "th2 ends within 0.1 deg of 20 deg", paper: "with almost no steady state error (Figs. 8-10)"}
  - {metric: rise_time, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, about: 0.6, tol: 0.15,
     claim: "th3 rises (10-90 %) in about 0.6 s after the set-point change at 10 s", paper: "the rise time for theta1, theta2 and theta3 approximately equals (0.6, 0.6 and 0.6) s (Figs. 8-10)",
     known_disagreement: "with eq. (21) as printed (no prefilter) and our ITAE + torque DE cost, the joints rise (10-90 %) in 0.69-0.75 s (th1), 0.10-0.15 s (th2) and 0.19-0.22 s (th3) after the three set-point changes: th2 and th3 much faster than the paper's 0.6 s. The paper gives neither gains nor cost; ITAE rewards a fast response, and a one-degree-of-freedom PID cannot set the rise time apart from the disturbance rejection that the coupled, gravity-loaded arm needs (the 2-DOF variant trlm_pid_2dof, tuned on the rise, shows 0.53-0.60 s as a fit)"}
  - {metric: overshoot, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, about: 0.1, tol: 0.1,
     claim: "th3 overshoots by about 0.1 %", paper: "very small overshoots (0.2, 0.2 and 0.1 %) (Figs. 8-10)",
     known_disagreement: "eq. (21) without a prefilter overshoots by 2.2-7.5 % (th1), 20-23 % (th2) and 2.9-8.6 % (th3), not 0.1-0.2 %: the integrator's zero of a PID acting on the full set-point step makes a fast loop overshoot; the paper's tiny overshoots need a slower or prefiltered set-point response (trlm_pid_2dof: at most 0.005 %). Neither the paper's gains nor its DE cost are given"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [10, 15], reference: 40, unit: deg, below: 0.1,
     claim: "th3 ends within 0.1 deg of 40 deg", paper: "with almost no steady state error (Figs. 8-10)"}
