# expect: 7: setpoint.f_c_max: expected a number greater than setpoint.f_c_d = 5, found 5
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5
  f_c_max: 5
