# --out naming a file
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --out scenarios/lag_loop.yaml --serial
