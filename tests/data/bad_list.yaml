# expect: 3: environment.k_c: expected a number or a range [lo, hi] of two numbers (a number in [0.0001, 1e+07]), found a list of 3 items
environment:
  k_c: [10.0, 20.0, 30.0]
  b_c: 0.3
setpoint:
  f_c_d: 5.0
