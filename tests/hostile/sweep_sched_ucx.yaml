# a ucx:// scheduler address (no UCX here)
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --scheduler ucx://127.0.0.1:8786
