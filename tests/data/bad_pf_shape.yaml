# expect: 8: controller.P_f: expected a symmetric 2x2 matrix [[a, c], [c, b]], found a row of 3 entries (row 0)
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  P_f: [[2.0, 0.06, 0.0], [0.06, 0.01]]
