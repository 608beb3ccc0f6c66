# --out below a read-only folder
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --out /sys/fs/cosim_results --serial
