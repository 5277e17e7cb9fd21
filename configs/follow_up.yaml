# The experimental follow-up's hand-tuned design: Spott, De Priester, Sanfelice,
# "An Experimentally Validated Hybrid Control Strategy for Robust Contact
# Detection and Force Regulation". Units: mm, s, N (unit mass).
#
# Their committed code sets the hysteresis band to 0 (gamma1 = gamma2); this
# file uses the values below instead, a band of 0.6 N around f_c_d. With the
# synthesised k_f, P_f and x1_d it fails three of verify's checks (gamma1 above
# gamma1_max, so ell_gamma1 meets L_VF(r_max); gamma2 above gamma2_max = f_c_d);
# 'hforce verify configs/follow_up.yaml --suggest' finds the nearest design that
# passes (docs/suggest.md).

environment:
  k_c: 10.0     # N/mm, contact stiffness
  b_c: 0.6      # N s/mm, contact damping

setpoint:
  f_c_d: 1.0    # N, desired contact force

controller:
  k_p: 10.0     # N/mm, position-loop gain
  k_d: 0.1      # N s/mm, position-loop damping
  gamma1: 0.7   # N, lower threshold
  gamma2: 1.3   # N, upper threshold
