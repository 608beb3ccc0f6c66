# Cross-run claims of seed 000 (cart double inverted pendulum with payload): statements that
# compare two runs, as expectations over runs: [a, b] (see cosim/analysis/claims.py).
# Section 4.1 compares the LQR with the trained (untuned) ANFIS; section 4.2 the LQR with the
# ANFIS whose gains were optimised: the paper's own gains (dip_anfis_paper_*).
paper: "seed 000"
description: "LQR against ANFIS: identical at (0.1, 0.1, -0.1), not at (0.1, 0.15, -0.15); settling and overshoot under each payload"
claims:
  # --- 4.1, point 1: "the two controllers are identical to each other ... the same settling
  # time of 2.5 s, and the same overshoot, for the cart position and the links' angles"
  - {runs: [dip_lqr_ic1, dip_anfis_ic1], combine: signal_difference, metric: max_abs,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], below: 0.005,
     claim: "LQR and ANFIS responses identical from (0.1, 0.1, -0.1): they differ by less than 5 % of the initial offsets (0.005 m, 0.005 rad) at every instant",
     paper: "the two controllers are identical to each other (Fig. 6)"}
  - {runs: [dip_lqr_ic1, dip_anfis_ic1], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.25,
     claim: "LQR and ANFIS settle at the same time from (0.1, 0.1, -0.1) (within 0.25 s)",
     paper: "the same settling time of 2.5 s (Fig. 6)"}
  - {runs: [dip_anfis_ic1, dip_lqr_ic1], combine: ratio, metric: max_abs,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], about: 1.0, tol: 0.05,
     claim: "LQR and ANFIS have the same overshoot from (0.1, 0.1, -0.1) (largest excursion within 5 %)",
     paper: "the same overshoot, for the cart position and the links' angles (Fig. 6)"}
  # (0.1, 0.15, -0.15) is a point of the ANFIS's training grid (LQR runs at R(3) from it,
  # controllers/designs/dip_payload_anfis.yaml, saw:): the comparisons from it are fits
  # --- 4.1, point 2: "the settling time is kept constant at 2.5 s and also the maximum
  # overshoot ... the two controllers are not identical ... The fuzzy controller has slightly
  # higher oscillations rather than the LQR one"
  - {runs: [dip_lqr_ic2, dip_anfis_ic2], combine: signal_difference, metric: max_abs,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], above: 0.005,
     fit: "LQR and ANFIS responses are not identical from (0.1, 0.15, -0.15): they differ by more than the 0.005 that makes them identical at (0.1, 0.1, -0.1)",
     paper: "the two controllers are not identical to each other (Fig. 7)"}
  - {runs: [dip_lqr_ic2, dip_anfis_ic2], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.25,
     fit: "LQR and ANFIS settle at the same time from (0.1, 0.15, -0.15) (within 0.25 s)",
     paper: "the settling time is kept constant at 2.5 s (Fig. 7)"}
  - {runs: [dip_anfis_ic2, dip_lqr_ic2], combine: ratio, metric: max_abs,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], about: 1.0, tol: 0.05,
     fit: "LQR and ANFIS have the same maximum overshoot from (0.1, 0.15, -0.15) (within 5 %)",
     paper: "and also the maximum overshoot (Fig. 7)"}
  - {runs: [dip_anfis_ic2, dip_lqr_ic2], combine: ratio, metric: iae, signal: "plant.x[2]", between: [1.0, 1.3],
     fit: "the ANFIS oscillates slightly more than the LQR from (0.1, 0.15, -0.15): link 1's integrated |theta| is 0-30 % larger",
     paper: "the fuzzy controller has slightly higher oscillations rather than the LQR one (Fig. 7)"}
  - {runs: [dip_anfis_ic2, dip_lqr_ic2], combine: ratio, metric: iae, signal: "plant.x[3]", between: [1.0, 1.3],
     fit: "the ANFIS oscillates slightly more than the LQR from (0.1, 0.15, -0.15): link 2's integrated |phi| is 0-30 % larger",
     paper: "the fuzzy controller has slightly higher oscillations rather than the LQR one (Fig. 7)",
     known_disagreement: "link 1's integrated |theta| is 1.1 % larger under the ANFIS (the claim above holds) but link 2's is 0.3 % smaller: our trained ANFIS reproduces the LQR more closely than the paper's does at this point (held-out relative RMS error of the force 0.1 %), so its extra oscillation is within 1 %"}
  # --- 4.2, load variation R(1): "nearly the same settling time at each mass ratio R, but
  # slightly lesser overshoot for the LQR controller"
  - {runs: [dip_anfis_paper_R1, dip_lqr_R1], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.5,
     claim: "at R(1) the ANFIS (the paper's gains) and the LQR settle at nearly the same time (within 0.5 s)",
     paper: "nearly the same settling time at each mass ratio R (Figs. 9, 10)",
     known_disagreement: "neither run settles within the 6 s of the experiment at R(1) (2 % band; LQR and ANFIS still oscillate slowly, the LQR's closed loop decays at about 0.33 1/s with the light payload), so the difference is undefined; both balance"}
  - {runs: [dip_anfis_paper_R1, dip_lqr_R1], combine: ratio, metric: max_abs,
     signals: ["plant.x[2]", "plant.x[3]"], between: [1.0, 1.3],
     claim: "at R(1) the LQR overshoots slightly less than the ANFIS (largest link angle, ANFIS / LQR, 1 to 1.3)",
     paper: "slightly lesser overshoot for the LQR controller (Figs. 9, 10)"}
  # --- 4.2, load variation R(2): "nearly the same settling time at each mass ratio R, but
  # slightly lesser overshoot for the LQR controller"
  - {runs: [dip_anfis_paper_R2, dip_lqr_R2], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.5,
     claim: "at R(2) the ANFIS (the paper's gains) and the LQR settle at nearly the same time (within 0.5 s)",
     paper: "nearly the same settling time at each mass ratio R (Figs. 9, 10)"}
  - {runs: [dip_anfis_paper_R2, dip_lqr_R2], combine: ratio, metric: max_abs,
     signals: ["plant.x[2]", "plant.x[3]"], between: [1.0, 1.3],
     claim: "at R(2) the LQR overshoots slightly less than the ANFIS (largest link angle, ANFIS / LQR, 1 to 1.3)",
     paper: "slightly lesser overshoot for the LQR controller (Figs. 9, 10)",
     known_disagreement: "with the paper's gains the ANFIS's largest link angle is 3.2 % above the LQR's at R(1) (holds) but 0.9 %, 2.3 % and 4.0 % below it at R(2), R(3), R(4); the cart's largest excursion is 4.6 % and 6.5 % above at R(1), R(2) and 1.0-1.6 % below at R(3), R(4). The untuned ANFIS is within 1.1 % of the LQR at every R. Most likely cause: Ku = 1.1066 raises the loop gain, which on our model shortens the first swing of the links with the heavier payloads; the paper does not quantify its 'slightly', and its figures are not digitised"}
  # --- 4.2, load variation R(3): "nearly the same settling time at each mass ratio R, but
  # slightly lesser overshoot for the LQR controller"
  - {runs: [dip_anfis_paper_R3, dip_lqr_R3], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.5,
     claim: "at R(3) the ANFIS (the paper's gains) and the LQR settle at nearly the same time (within 0.5 s)",
     paper: "nearly the same settling time at each mass ratio R (Figs. 9, 10)"}
  - {runs: [dip_anfis_paper_R3, dip_lqr_R3], combine: ratio, metric: max_abs,
     signals: ["plant.x[2]", "plant.x[3]"], between: [1.0, 1.3],
     claim: "at R(3) the LQR overshoots slightly less than the ANFIS (largest link angle, ANFIS / LQR, 1 to 1.3)",
     paper: "slightly lesser overshoot for the LQR controller (Figs. 9, 10)",
     known_disagreement: "with the paper's gains the ANFIS's largest link angle is 3.2 % above the LQR's at R(1) (holds) but 0.9 %, 2.3 % and 4.0 % below it at R(2), R(3), R(4); the cart's largest excursion is 4.6 % and 6.5 % above at R(1), R(2) and 1.0-1.6 % below at R(3), R(4). The untuned ANFIS is within 1.1 % of the LQR at every R. Most likely cause: Ku = 1.1066 raises the loop gain, which on our model shortens the first swing of the links with the heavier payloads; the paper does not quantify its 'slightly', and its figures are not digitised"}
  # --- 4.2, load variation R(4): "nearly the same settling time at each mass ratio R, but
  # slightly lesser overshoot for the LQR controller"
  - {runs: [dip_anfis_paper_R4, dip_lqr_R4], combine: difference, metric: settling_time,
     signals: ["plant.x[1]", "plant.x[2]", "plant.x[3]"], reference: 0, band: 2%, about: 0, tol: 0.5,
     claim: "at R(4) the ANFIS (the paper's gains) and the LQR settle at nearly the same time (within 0.5 s)",
     paper: "nearly the same settling time at each mass ratio R (Figs. 9, 10)"}
  - {runs: [dip_anfis_paper_R4, dip_lqr_R4], combine: ratio, metric: max_abs,
     signals: ["plant.x[2]", "plant.x[3]"], between: [1.0, 1.3],
     claim: "at R(4) the LQR overshoots slightly less than the ANFIS (largest link angle, ANFIS / LQR, 1 to 1.3)",
     paper: "slightly lesser overshoot for the LQR controller (Figs. 9, 10)",
     known_disagreement: "with the paper's gains the ANFIS's largest link angle is 3.2 % above the LQR's at R(1) (holds) but 0.9 %, 2.3 % and 4.0 % below it at R(2), R(3), R(4); the cart's largest excursion is 4.6 % and 6.5 % above at R(1), R(2) and 1.0-1.6 % below at R(3), R(4). The untuned ANFIS is within 1.1 % of the LQR at every R. Most likely cause: Ku = 1.1066 raises the loop gain, which on our model shortens the first swing of the links with the heavier payloads; the paper does not quantify its 'slightly', and its figures are not digitised"}
