# an http:// scheduler address
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --scheduler http://127.0.0.1:8786
