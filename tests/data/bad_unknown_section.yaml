# expect: 3: enviroment: expected a section name, found 'enviroment' (did you mean 'environment'?)
# expect: environment: expected a mapping with k_c and b_c, found nothing (the section is required; is 'enviroment' a misspelling?)
enviroment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
