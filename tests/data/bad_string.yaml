# expect: 3: environment.k_c: expected a number in [0.0001, 1e+07], found 'abc' (a string)
environment:
  k_c: abc
  b_c: 0.3
setpoint:
  f_c_d: 5.0
