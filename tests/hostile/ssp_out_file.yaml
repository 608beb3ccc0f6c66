# export-ssp --out naming a file
# expect: exit2
# args: export-ssp lag_loop --out scenarios/lag_loop.yaml
