# expect: 3: environment.k_c: expected a positive number, found 'abc' (a string)
environment:
  k_c: abc
  b_c: 0.3
setpoint:
  f_c_d: 5.0
