# expect: 8: controller.k_d: expected a number in [1e-06, 1e+06], found -2
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  k_d: -2
