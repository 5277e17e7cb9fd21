# The paper's printed worked example, taken at face value: Carloni, Sanfelice,
# Teel, Melchiorri, "A Hybrid Control Strategy for Robust Contact Detection and
# Force Regulation", Section VII ("Nominal case"). Units: mm, s, N (unit mass).
#
# Every controller number below is printed in Section VII. This design does
# NOT verify: the printed a = 2, b = 0.01, c = 0.06 do not satisfy eq. (9),
# and with them Q_f = -(A_F^T P_f + P_f A_F) is indefinite for k_f = 40, so
# V_F is no Lyapunov function of the force loop (docs/method.md, section 9).
#   hforce verify configs/paper_printed.yaml   # exit 1, the Q_f check fails
# For a design that passes: hforce design configs/paper_example.yaml -o d.yaml

environment:
  k_c: 10.0     # N/mm, contact stiffness (soft material), Section VII
  b_c: 0.3      # N s/mm, contact damping, Section VII

setpoint:
  f_c_d: 5.0    # N, desired contact force, Section VII

controller:
  k_p: 2.0      # N/mm, position-loop gain, Section VII (Lemmas 6.1, 6.2)
  k_d: 0.5      # N s/mm, position-loop damping, Section VII
  k_f: 40.0     # force-loop gain, Section VII ("we choose k_f = 40")
  P_f: [[2.0, 0.06], [0.06, 0.01]]   # [a c; c b], a = 2, b = 0.01, c = 0.06, Section VII
  gamma1: 0.61  # N, hysteresis threshold ell_gamma1, Section VII
  gamma2: 1.98  # N, hysteresis threshold ell_gamma2, Section VII
  x1_d: 1.58    # mm, position set-point, Section VII
