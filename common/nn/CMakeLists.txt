# lodge_nn: see common/CMakeLists.txt. (Not yet built.)
