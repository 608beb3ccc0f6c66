# zero workers
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --workers 0
