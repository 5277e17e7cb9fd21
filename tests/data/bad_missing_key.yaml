# expect: 3: environment.b_c: expected a positive number, found nothing (the key is required)
# expect: 5: setpoint.f_c_d: expected a positive number, found nothing (the key is required)
environment:
  k_c: 10.0
setpoint:
  f_c_max: 8.0
