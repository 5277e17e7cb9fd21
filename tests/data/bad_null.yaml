# expect: 3: environment.k_c: expected a positive number, found null
environment:
  k_c:
  b_c: 0.3
setpoint:
  f_c_d: 5.0
