# expect: the file is empty (nothing but blank lines and comments)
