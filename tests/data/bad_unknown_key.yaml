# expect: 9: controller.kf: expected a key of controller, found 'kf' (did you mean 'k_f'?)
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  k_p: 2.0
  kf: 40.0
