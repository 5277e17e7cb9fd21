# expect: 4: environment.b_c: expected a number in [1e-06, 10000], found 0
environment:
  k_c: 10.0
  b_c: 0
setpoint:
  f_c_d: 5.0
