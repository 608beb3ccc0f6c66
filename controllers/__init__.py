"""The controller library: one declaration per controller, `<plant>_<law>.py`.

Each module has `design() -> dict` (computes the numbers, deterministic; `make design` stores
them in designs/<plant>_<law>.yaml) and `system(design) -> System` (the control law built from
stored numbers). `cosim.control.designs.load_design(name)` reads a stored design.

Every law takes the measured plant state x[1..n] and references r[...], outputs u[1..m]:

    dip_payload_lqr, _anfis, _anfis_paper, _anfis_tuned
                                            r[1] cart position set-point (m)       u[1] force
    trlm_pid                                r[1..3] joint angle set-points (rad)   u[1..3] torques
    coaxial_arm_lq, _lqi, _pd, _lq_d1ms     r[1] arm-tip angle set-point (rad),
                                            r[2] wheel-speed set-point (rad/s)     u[1..3]

Each has a parameter `sample_period` (the Co-Simulation interface holds u for that long).
Sampled at 1 ms the coaxial LQ, LQI and PD loops are unstable (`python -m
cosim.control.sampling <name> <period>`); coaxial_arm_lq_d1ms is designed for 1 ms.
"""
