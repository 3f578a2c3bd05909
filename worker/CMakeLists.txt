# (Not yet built.)
