# expect: 3: expected valid YAML, found character '\t' that cannot start any token (YAML indents with spaces, never tabs)
environment:
	k_c: 10.0
