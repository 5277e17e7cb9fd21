# expect: 9: controller.rho: expected a number in (0, 1), found 1
# expect: 10: controller.gamma1_position: expected a number in [0, 1], found 1.5
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  rho: 1
  gamma1_position: 1.5
