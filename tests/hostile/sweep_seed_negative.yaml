# a negative seed (numpy refuses it)
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --seed -1 --serial
