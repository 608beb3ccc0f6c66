# an unclosed IPv6 bracket
# expect: exit2
# args: sweep lag_loop --vary plant.y=1,2 --scheduler tcp://[::1
