name: lqi_3deg
description: "Coaxial robot, continuous LQI tracks a 3 deg/s wheel-speed pulse (2-7 s)."
paper: "seed 002 (coaxial two-wheel robot with arm), wheel-speed pulse experiment, Figs. 9-11"
stop_time: 10
step: 1.0e-3
record_step: 1.0e-2                 # samples in the CSV; the solver steps on its own
components:
  plant: {fmu: coaxial_arm, interface: model-exchange}
  ctrl:  {fmu: coaxial_arm_lqi, interface: model-exchange}
solver: {method: cvode-bdf, rtol: 1.0e-6, atol: 1.0e-8}   # stiff: LQ pole near -23 000 rad/s
signals:
  wheel_speed_ref: {pulse: {low: 0, high: 3, start: 2, stop: 7}, unit: deg/s}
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
     claim: "body 3 (the arm tip) stays at 0 deg throughout (within 1 deg)", paper: "Body 3 maintains 0 deg (Fig. 9 (3 deg/s))"}
  - {metric: peak_to_peak, signal: "plant.x[1]", window: [2, 10], above: 1.0, unit: deg,
     claim: "body 1 sways greatly: its angle (theta1) swings by more than 1 deg peak to peak (our reading of a sway visible on the paper's figure in degrees; the paper gives no number)", paper: "Body1 and Body2 sway greatly (Fig. 9)",
     known_disagreement: "under LQI at 3 deg/s body 1 swings by 0.52 deg peak to peak over 2-10 s (bodies 1 and 2: 0.52 and 0.19 deg; at 120 deg/s under LQ: 21.8 and 1.4 deg). The former test, a ratio against the arm tip held at about 1e-4 deg, could not fail; in degrees our 3 deg/s sway is small. The paper's Fig. 9 sway may be larger because its Table 2 parameters (missing from the text) differ from our identified set"}
  - {metric: peak_to_peak, signal: "plant.x[2]", window: [2, 10], above: 1.0, unit: deg,
     claim: "body 2 sways greatly: its angle (theta1 + theta2) swings by more than 1 deg peak to peak (our reading of a sway visible on the paper's figure in degrees; the paper gives no number)", paper: "Body1 and Body2 sway greatly (Fig. 9)",
     known_disagreement: "under LQI at 3 deg/s body 2 swings by 0.19 deg peak to peak over 2-10 s (bodies 1 and 2: 0.52 and 0.19 deg; at 120 deg/s under LQ: 21.8 and 1.4 deg). The former test, a ratio against the arm tip held at about 1e-4 deg, could not fail; in degrees our 3 deg/s sway is small. The paper's Fig. 9 sway may be larger because its Table 2 parameters (missing from the text) differ from our identified set"}
  - {metric: correlation, signals: ["plant.x[1]", "plant.x[2]"], window: [2, 10], below: -0.5,
     claim: "bodies 1 and 2 change symmetrically: their angles move in opposite directions (correlation below -0.5)", paper: "the angles of Body1 and Body2 change symmetrically (Fig. 9)",
     known_disagreement: "bodies 1 and 2 do move in opposite directions (correlation of theta1 with theta1 + theta2 -0.47 over 2-10 s), but less strictly than the -0.5 we read into 'symmetrically': body 2's absolute angle also follows the slower wheel-speed transient"}
  - {metric: peak_to_peak, signal: plant.tip_height, window: [2, 10], above: 1.0, unit: mm,
     claim: "body 3 sways vertically: the tray's height swings by more than 1 mm (our reading of a visible sway; the paper gives no number)",
     paper: "Body3 sways vertically by adjusting the position of the center of gravity (Fig. 9)",
     known_disagreement: "the tray's height swings by 0.0007 mm over 2-10 s at 3 deg/s (0.92 mm under LQ and 1.67 mm under PD at 120 deg/s). A height is second order in the body angles, and at 3 deg/s bodies 1 and 2 sway by at most 0.27 and 0.16 deg, so no reading of 'sways vertically' as a height fits this run; the other reading, body 3's angle swaying about the vertical, contradicts the paper's own 'Body 3 maintains 0 deg' (it stays within 2e-4 deg here). The paper's Fig. 9 sway may be larger because its Table 2 parameters (missing from the text) differ from our identified set"}
