# expect: 3: environment.k_c: expected a number in [0.0001, 1e+07], found '1e3' (a string) (YAML reads this as text; write 1000.0 for a number)
environment:
  k_c: 1e3
  b_c: 0.3
setpoint:
  f_c_d: 5.0
