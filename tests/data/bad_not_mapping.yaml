# expect: 2: expected a mapping with 'environment' and 'setpoint', found a list of 2 items
- k_c: 10.0
- b_c: 0.3
