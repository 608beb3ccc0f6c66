# a connected input: a connection overwrites the value (ran identical points)
# expect: exit2
# args: sweep lag_loop --vary plant.u[1]=0,50,-50 --serial
