name: trlm_pid_payload_change
description: "TRLM, modified PID holding (90, 30, 30) deg; end mass m3 grows from 3 kg to 4 kg at t = 5 s"
paper: "seed 001 (three-link rigid manipulator), Section 5, modified PID; payload change (our experiment)"
stop_time: 10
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
  - {metric: steady_state_error, signal: "plant.x[1]", window: [0, 5], reference: 90, unit: deg, below: 0.1, check: "target held before the payload change",
     known_disagreement: "th1 is 0.27 deg short of 90 deg at 5 s, before the payload change: the slow integral of joint 1 under eq. (21) with our DE gains (see trlm_pid_multistep)"}
  - {metric: steady_state_error, signal: "plant.x[1]", window: [5, 10], reference: 90, unit: deg, below: 0.1, check: "the integral action removes the error after the end mass grows 3 -> 4 kg"}
  - {metric: steady_state_error, signal: "plant.x[5]", window: [5, 10], reference: 30, unit: deg, below: 0.1, check: "and for joint 3"}
events:
  - {at: 5.0, set: {plant.m3: {value: 4.0, unit: kg}}, note: "a 1 kg payload is gripped"}
