# a Python object tag on a mapping
# expect: exit2
# args: sweep scenarios/sweep_file_python_tag_map.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary: !!python/object/new:os.system {a: 1}
