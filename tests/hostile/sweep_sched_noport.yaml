# a scheduler address without a port
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --scheduler localhost
