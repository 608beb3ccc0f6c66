# a range whose span overflows to inf (every row was 'error')
# expect: exit2
# args: sweep lag_loop --vary plant.y=-1e308:1e308:3 --serial
