# expect: 8: controller.P_f: expected a symmetric matrix, found P_f[0][1] = 0.06 but P_f[1][0] = 0.07
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  P_f:
    - [2.0, 0.06]
    - [0.07, 0.01]
