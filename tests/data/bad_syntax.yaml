# expect: 5: expected valid YAML, found could not find expected ':' (while scanning a simple key on line 4)
environment:
  k_c: 10.0
  b_c 0.3
setpoint:
  f_c_d: 5.0
