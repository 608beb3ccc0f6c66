# a --name that reads like a flag
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --serial --name=-rf
