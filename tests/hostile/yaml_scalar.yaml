# a scalar
# expect: exit2
just text
