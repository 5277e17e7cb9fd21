# expect: 3: environment.b_c: expected a number in [1e-06, 10000], found nothing (the key is required)
# expect: 5: setpoint.f_c_d: expected a number in [1e-06, 1e+06], found nothing (the key is required)
environment:
  k_c: 10.0
setpoint:
  f_c_max: 8.0
