# inf among the values
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,inf --serial
