# a Python object tag on a list (the safe loader built it as a plain list)
# expect: exit2
# args: sweep scenarios/sweep_file_python_tag.yaml --serial
sweep:
  name: s_hostile
  scenario: lag_loop
  vary:
    plant.y: !!python/object/apply:os.system ["touch canary"]
