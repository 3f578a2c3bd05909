# lodge_random: see common/CMakeLists.txt. (Not yet built.)
