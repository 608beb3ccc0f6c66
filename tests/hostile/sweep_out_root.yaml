# --out naming the root of the file system
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --out / --serial
