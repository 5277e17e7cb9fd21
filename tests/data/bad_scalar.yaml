# expect: 2: expected a mapping with 'environment' and 'setpoint', found 'just some text' (a string)
just some text
