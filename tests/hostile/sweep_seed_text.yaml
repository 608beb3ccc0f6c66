# a seed that is not a number
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --seed x --serial
