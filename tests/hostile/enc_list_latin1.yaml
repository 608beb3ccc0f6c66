# expect: list
# args: list
name: enc_list_latin1
ÿþ
