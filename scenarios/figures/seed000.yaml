# The figures of seed 000 (double inverted pendulum with payload), in the paper's layout:
# a) cart, b) first link, c) second link, each in its own panel, the controllers overlaid.
paper: "seed 000"
title: "Double inverted pendulum with payload: LQR and ANFIS"
figures:
  - name: fig04_control_surface
    title: "Fig. 4: the trained ANFIS's control surface, u(E, EC)"
    image: controllers/designs/dip_payload_anfis_surface.png
    caption: "Drawn by make design from the trained rule base (controllers/designs/dip_payload_anfis.yaml)."

  - name: fig06_ic1
    title: "Fig. 6: LQR and ANFIS from (0.1 m, 0.1 rad, -0.1 rad)"
    runs: {LQR: dip_lqr_ic1, ANFIS: dip_anfis_ic1, "ANFIS, the paper's gains": dip_anfis_paper_ic1, "ANFIS, our GA gains": dip_anfis_tuned_ic1}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig07_ic2
    title: "Fig. 7: a point at the boundary of the training data, (0.1 m, 0.15 rad, -0.15 rad)"
    runs: {LQR: dip_lqr_ic2, ANFIS: dip_anfis_ic2, "ANFIS, the paper's gains": dip_anfis_paper_ic2, "ANFIS, our GA gains": dip_anfis_tuned_ic2}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig08_ic3
    title: "Fig. 8: working range extension, (0.1 m, 0.15 rad, -0.19 rad)"
    runs: {LQR: dip_lqr_ic3, ANFIS: dip_anfis_ic3, "ANFIS, the paper's gains": dip_anfis_paper_ic3, "ANFIS, our GA gains": dip_anfis_tuned_ic3}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig09_lqr_load
    title: "Fig. 9: LQR against load variation, R(1)-R(5) (designed at R(3))"
    runs: {"R(1), m3 = 0.093 kg": dip_lqr_R1, "R(2), m3 = 0.234 kg": dip_lqr_R2, "R(3), m3 = 0.432 kg": dip_lqr_R3, "R(4), m3 = 0.687 kg": dip_lqr_R4, "R(5), m3 = 0.998 kg": dip_lqr_R5}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig10_anfis_paper_load
    title: "Fig. 10: ANFIS with the paper's gains (eq. 15) against load variation, R(1)-R(5)"
    runs: {"R(1), m3 = 0.093 kg": dip_anfis_paper_R1, "R(2), m3 = 0.234 kg": dip_anfis_paper_R2, "R(3), m3 = 0.432 kg": dip_anfis_paper_R3, "R(4), m3 = 0.687 kg": dip_anfis_paper_R4, "R(5), m3 = 0.998 kg": dip_anfis_paper_R5}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig10a_anfis_load
    title: "Fig. 10 with unit scaling gains (the trained ANFIS alone), R(1)-R(5)"
    runs: {"R(1), m3 = 0.093 kg": dip_anfis_R1, "R(2), m3 = 0.234 kg": dip_anfis_R2, "R(3), m3 = 0.432 kg": dip_anfis_R3, "R(4), m3 = 0.687 kg": dip_anfis_R4, "R(5), m3 = 0.998 kg": dip_anfis_R5}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}

  - name: fig10b_anfis_tuned_load
    title: "Fig. 10 with our GA-tuned ANFIS gains, R(1)-R(5)"
    runs: {"R(1), m3 = 0.093 kg": dip_anfis_tuned_R1, "R(2), m3 = 0.234 kg": dip_anfis_tuned_R2, "R(3), m3 = 0.432 kg": dip_anfis_tuned_R3, "R(4), m3 = 0.687 kg": dip_anfis_tuned_R4, "R(5), m3 = 0.998 kg": dip_anfis_tuned_R5}
    panels:
      - {title: "a) cart", signal: "plant.x[1]", unit: m, quantity: cart position y}
      - {title: "b) first link", signal: "plant.x[2]", unit: deg, quantity: link 1 angle theta}
      - {title: "c) second link", signal: "plant.x[3]", unit: deg, quantity: link 2 angle phi}
