# self-reference
# expect: exit2
name: yaml_recursive
a: &a [1, *a]
