name: trlm_free
description: "Three-link manipulator, free response from x(0) = [0.175, 0, 0.25, 0, 0.275, 0], no torque"
paper: "seed 001 (three-link rigid manipulator), Section 3, Figs. 2-4"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2
components:
  plant:
    fmu: trlm
    interface: model-exchange
    start: {th1: {value: 0.175, unit: rad}, th2: {value: 0.25, unit: rad}, th3: {value: 0.275, unit: rad}}
solver: {method: cvode-bdf, rtol: 1.0e-9, atol: 1.0e-11}
record: [plant.x, plant.tip_x, plant.tip_z]
plots:
  - {title: "joint angles th1 (from the downward vertical), th2, th3 (relative)", signals: ["plant.x[1]", "plant.x[3]", "plant.x[5]"], unit: deg}
  - {title: "joint rates", signals: ["plant.x[2]", "plant.x[4]", "plant.x[6]"], unit: deg/s}
expect:
  # The paper: oscillatory without torque; each link's speed falls to zero where it turns and
  # grows again (Figs. 2-4). A link that turns back and forth has a rate that changes sign;
  # an overdamped, diverging or static model would not. The paper gives no period to compare.
  - {metric: sign_changes, signal: "plant.x[2]", window: [0, 10], above: 5,
     claim: "oscillatory: link 1 turns back (th1's rate changes sign) more than 5 times in 10 s",
     paper: "the system performance is oscillatory under no torques applied; the velocity of the link decreases ... till it becomes zero at the point of changing direction, then it starts to increase again (Figs. 2-4)"}
  - {metric: sign_changes, signal: "plant.x[4]", window: [0, 10], above: 5,
     claim: "oscillatory: link 2 turns back (th2's rate changes sign) more than 5 times in 10 s",
     paper: "oscillatory under no torques applied (Figs. 2-4)"}
  - {metric: sign_changes, signal: "plant.x[6]", window: [0, 10], above: 5,
     claim: "oscillatory: link 3 turns back (th3's rate changes sign) more than 5 times in 10 s",
     paper: "oscillatory under no torques applied (Figs. 2-4)"}
  # ours: without friction the energy is conserved, so the swing keeps its size (a check of
  # the derived equations and of the integrator, not a statement of the paper)
  - {metric: max_abs, signal: "plant.x[1]", window: [7, 10], above: 0.1575, unit: rad,
     check: "undamped: th1 still swings at least 90 % of its 0.175 rad start after 7 s (no friction, energy conserved)"}
  - {metric: max_abs, signal: "plant.x[3]", window: [7, 10], above: 0.225, unit: rad,
     check: "undamped: th2 still swings at least 90 % of its 0.25 rad start after 7 s"}
  - {metric: max_abs, signal: "plant.x[5]", window: [7, 10], above: 0.2475, unit: rad,
     check: "undamped: th3 still swings at least 90 % of its 0.275 rad start after 7 s"}
