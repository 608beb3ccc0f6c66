# an unknown engine (every row was 'error', exit 0)
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --engine garbage --serial
