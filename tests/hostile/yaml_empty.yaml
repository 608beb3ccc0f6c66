# an empty file
# expect: exit2
