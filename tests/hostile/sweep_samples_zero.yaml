# zero draws
# expect: exit2
# args: sweep lag_loop --vary plant.y=normal(0,1) --samples 0 --serial
