# The paper's worked example: Carloni, Sanfelice, Teel, Melchiorri, "A Hybrid
# Control Strategy for Robust Contact Detection and Force Regulation",
# Section VII ("Nominal case"). Units: mm, s, N (unit mass).
#
# Table I prints k_f = 16 in this row (k_c = 10); that is a misprint for the
# k_f = 40 of the text: with 16 no admissible P_f gives the printed x2* = 4.40.

environment:
  k_c: 10.0     # N/mm, contact stiffness (soft material), Section VII
  b_c: 0.3      # N s/mm, contact damping, Section VII

setpoint:
  f_c_d: 5.0    # N, desired contact force, Section VII

controller:
  k_f: 40.0     # force-loop gain, Section VII (k_f k_c = 400, i.e. 20 rad/s)
  # Section VII's position gains, for the paper's unit mass of 1 N s^2/mm (1000 kg);
  # pinned here so that the reproduced numbers never depend on the defaults:
  k_p: 2.0      # N/mm, position-loop gain
  k_d: 0.5      # N s/mm, position-loop damping
  # The thresholds and set-point are synthesised by Section V, items a)-e):
  # gamma1 = 0.61 N, gamma2 = 1.98 N and x1_d = 1.58 mm in the paper.
