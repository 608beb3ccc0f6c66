# expect: exit2
name: enc_bom
stop_time: x
