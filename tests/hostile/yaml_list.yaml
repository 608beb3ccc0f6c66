# a list, not a mapping
# expect: exit2
- name: x
- stop_time: 1
