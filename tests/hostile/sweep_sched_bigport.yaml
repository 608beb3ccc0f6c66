# a port beyond 65535
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --scheduler tcp://127.0.0.1:99999
