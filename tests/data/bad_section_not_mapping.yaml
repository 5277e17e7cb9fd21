# expect: 2: environment: expected a mapping with k_c and b_c, found 5
environment: 5
setpoint:
  f_c_d: 5.0
