# --out naming a folder nobody may write into
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --out /sys/fs --serial
