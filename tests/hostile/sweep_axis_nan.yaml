# nan among the values
# expect: exit2
# args: sweep lag_loop --vary plant.y=nan,1 --serial
