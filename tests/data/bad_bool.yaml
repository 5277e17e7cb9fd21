# expect: 3: environment.k_c: expected a number in [0.0001, 1e+07], found true (a boolean)
environment:
  k_c: true
  b_c: 0.3
setpoint:
  f_c_d: 5.0
