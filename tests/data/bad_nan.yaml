# expect: 3: environment.k_c: expected a finite number, found .nan
environment:
  k_c: .nan
  b_c: 0.3
setpoint:
  f_c_d: 5.0
