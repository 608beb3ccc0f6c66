# mapping as key
# expect: exit2
? {a: 1}
: 2
name: yaml_key_mapping
