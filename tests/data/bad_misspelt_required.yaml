# expect: 3: environment.k_c: expected a number in [0.0001, 1e+07], found nothing (the key is required; is 'kc' a misspelling?)
# expect: 4: environment.kc: expected a key of environment, found 'kc' (did you mean 'k_c'?)
environment:
  kc: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
