# expect: 5: environment.k_c: expected each key at most once, found 'k_c' again (first given on line 3; the last one would win)
environment:
  k_c: 10.0
  b_c: 0.3
  k_c: 100.0
setpoint:
  f_c_d: 5.0
