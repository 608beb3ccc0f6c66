# Cross-run claims of seed 002 (coaxial two-wheel robot with arm): statements that compare two
# runs. Each entry is an expectation as in a scenario's expect:, over runs: [a, b] combined by
# `combine` (difference: m(a) - m(b); ratio: m(a) / m(b); signal_difference: the metric of
# a(t) - b(t)). `python -m cosim list --claims` evaluates them with the scenarios' verdicts.
paper: "seed 002"
description: "Coaxial two-wheel robot with a two-link arm: PD against LQ (Fig. 10), LQI against LQ (Fig. 11)"
claims:
  # Fig. 10, 120 deg/s: "the posture angles of Body 1 and Body 2 fluctuate more in PD control";
  # "the maximum posture angle of each body is larger in PD control"
  - {runs: [pd_120deg, lq_120deg], combine: ratio, metric: max_abs, signal: "plant.x[1]", above: 1.0,
     claim: "PD sways body 1 more than LQ (largest |theta1|, PD / LQ)",
     paper: "the posture angles of Body 1 and Body 2 fluctuate more in PD control (Fig. 10)"}
  - {runs: [pd_120deg, lq_120deg], combine: ratio, metric: max_abs, signal: "plant.x[2]", above: 1.0,
     claim: "PD sways body 2 more than LQ (largest |theta1 + theta2|, PD / LQ)",
     paper: "the posture angles of Body 1 and Body 2 fluctuate more in PD control (Fig. 10)",
     known_disagreement: "body 2's largest absolute angle is 0.27 deg under PD against 1.11 deg under LQ (body 1: 14.9 against 11.0 deg, as the paper says). The paper gives no PD gains; ours hold body 2's absolute angle with its own stiff PD channel (u_p2: Kp 19.5, Kd 1.96, from the first DE stage, which weighed the tip and the wheel speed), so body 2 barely moves. Only the two wheel gains were fitted to the paper's description; a softer body-2 channel would sway it more"}
  - {runs: [pd_120deg, lq_120deg], combine: ratio, metric: max_abs, signal: plant.theta_tip, unit: deg,
     above: 1.0,
     claim: "the arm tip's largest angle is larger under PD than under LQ (PD / LQ)",
     paper: "the maximum posture angle of each body is larger in PD control (Fig. 10)"}
  # section 5: "PD contains more instability due to swaying vertically"
  - {runs: [pd_120deg, lq_120deg], combine: ratio, metric: peak_to_peak, signal: plant.tip_height,
     window: [2, 10], unit: mm, above: 1.0,
     claim: "body 3 sways more vertically under PD than under LQ (tray height peak-to-peak, PD / LQ)",
     paper: "PD contains more instability due to swaying vertically (section 5)"}
  # "PD control has overshoot, but the rising speed is faster"; LQ "has a poorer followability"
  - {runs: [pd_120deg, lq_120deg], combine: ratio, metric: rise_time, signal: plant.phi_dot, window: [2, 7],
     reference: 120, unit: deg/s, below: 1.0,
     claim: "PD rises to the 120 deg/s wheel speed faster than LQ (rise time, PD / LQ)",
     paper: "the rising speed is faster (Fig. 10)"}
  # Fig. 11: "the stability of the rotation speed of the wheels to the target value was increased
  # by 1.7 [s]". No band is stated: the 2 % band is the default, the 5 % verdict is shown beside it.
  - {runs: [lq_120deg, lqi_120deg], combine: difference, metric: settling_time, signal: plant.phi_dot,
     window: [2, 7], reference: 120, unit: deg/s, band: 2%, about: 1.7, tol: 0.3,
     claim: "LQI settles the 120 deg/s wheel speed 1.7 s sooner than LQ (settling LQ - LQI)",
     paper: "stability of the wheel speed increased by 1.7 s (Fig. 11)"}
  - {runs: [lqi_120deg, lq_120deg], combine: ratio, metric: max_abs, signal: plant.theta_tip, unit: deg,
     below: 1.0,
     claim: "LQI keeps body 3 (the arm tip) closer to 0 deg than LQ (largest |tip angle|, LQI / LQ)",
     paper: "posture angle of the Body 3 and the rotation speed of the wheels was better (section 5)",
     known_disagreement: "the arm tip's largest angle is 0.0076 deg under LQI against 0.0056 deg under LQ at 120 deg/s: both stay within 0.01 deg, and LQI's is 36 % larger. The LQI gains reproduce Table 3 (29 of 30 entries), so this is the paper's model too; its 'better' may refer to the tip's offset while driving, which LQI's integrator removes (final tip angle -0.00013 deg against 0.00028 deg under LQ)"}
