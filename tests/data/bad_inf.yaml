# expect: 9: controller.gamma1: expected a finite number, found -.inf
# expect: 10: controller.k_p: expected a finite number, found .inf
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  gamma1: -.inf
  k_p: .inf
