# expect: expected a mapping with 'environment' and 'setpoint', found an empty file
# (nothing but comments: YAML reads this as an empty document)
