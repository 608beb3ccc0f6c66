name: trlm_pid_step
description: "TRLM, modified PID: step from (45, 90, -90) deg to (90, 30, 30) deg"
paper: "seed 001 (three-link rigid manipulator), Section 5, modified PID; Figs. 5-7, text p. 265/284"
stop_time: 6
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
  setpoint: {constant: [90, 30, 30], unit: deg}
connections:
  - plant.x -> ctrl.x
  - setpoint -> ctrl.r          # r[1..3]: set-points of th1, th2, th3
  - ctrl.u -> plant.u
record: [plant.x, ctrl.u, setpoint]
plots:
  - {title: "joint angles and set-points", signals: ["plant.x[1]", "plant.x[3]", "plant.x[5]", setpoint], unit: deg}
  - {title: "joint torques", signals: [ctrl.u], unit: N.m}
expect:
  - {metric: settling_time, signal: "plant.x[1]", reference: 90, unit: deg, band: 2%, below: 4.0,
     fit: "th1 reaches 90 deg (2 % band) in less than 4 s (the DE cost ran this step)", paper: "gets the links to the desired positions in a short time (less than 4 seconds) (Figs. 5-7)"}
  - {metric: steady_state_error, signal: "plant.x[1]", reference: 90, unit: deg, below: 0.1,
     fit: "th1: no steady-state error (within 0.1 deg at the end; the DE cost ran this step)", paper: "a rapid response for the system with no steady state error (Figs. 5-7)",
     known_disagreement: "th1 overshoots 90 deg and comes back slowly: it is still 0.14 deg above 90 deg over the last 0.3 s of the run (0.13 deg above at 6 s; inside the 2 % band from 2.77 s on, so it settles in time): the small integral gain our DE gave joint 1 (Ki = 43.6) unwinds its integrated error slowly"}
  - {metric: settling_time, signal: "plant.x[3]", reference: 30, unit: deg, band: 2%, below: 4.0,
     fit: "th2 reaches 30 deg (2 % band) in less than 4 s (the DE cost ran this step)", paper: "gets the links to the desired positions in a short time (less than 4 seconds) (Figs. 5-7)"}
  - {metric: steady_state_error, signal: "plant.x[3]", reference: 30, unit: deg, below: 0.1,
     fit: "th2: no steady-state error (within 0.1 deg at the end; the DE cost ran this step)", paper: "a rapid response for the system with no steady state error (Figs. 5-7)"}
  - {metric: settling_time, signal: "plant.x[5]", reference: 30, unit: deg, band: 2%, below: 4.0,
     fit: "th3 reaches 30 deg (2 % band) in less than 4 s (the DE cost ran this step)", paper: "gets the links to the desired positions in a short time (less than 4 seconds) (Figs. 5-7)"}
  - {metric: steady_state_error, signal: "plant.x[5]", reference: 30, unit: deg, below: 0.1,
     fit: "th3: no steady-state error (within 0.1 deg at the end; the DE cost ran this step)", paper: "a rapid response for the system with no steady state error (Figs. 5-7)"}
