# expect: 3: environment.k_c: expected a positive number, found nothing (the key is required; is 'kc' a misspelling?)
# expect: 4: environment.kc: expected a key of environment, found 'kc' (did you mean 'k_c'?)
environment:
  kc: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
