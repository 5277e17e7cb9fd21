# expect: 3: environment.k_c: expected a positive number, found a list of 2 items
environment:
  k_c: [10.0, 20.0]
  b_c: 0.3
setpoint:
  f_c_d: 5.0
