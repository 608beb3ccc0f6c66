# four axes of 65536 points (int64 overflowed to 0 points, exit 0)
# expect: exit2
# args: sweep lag_loop --vary plant.y=0:1:65536 --vary ctrl.K[1,1]=0:1:65536 --vary r.after=0:1:65536 --vary plant.k=1:2:65536 --serial
