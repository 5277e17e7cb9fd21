# expect: 4: environment.b_c: expected a positive number, found 0
environment:
  k_c: 10.0
  b_c: 0
setpoint:
  f_c_d: 5.0
