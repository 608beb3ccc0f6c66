# tab indentation
# expect: exit2
name: yaml_tabs
stop_time:		1
components:
	plant: x
