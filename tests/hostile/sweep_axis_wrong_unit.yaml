# an axis in a unit the variable cannot take (every row was 'invalid', exit 0)
# expect: exit2
# args: sweep lag_loop --vary 'plant.y=1,2 N' --serial
