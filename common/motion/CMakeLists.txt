# lodge_motion: see common/CMakeLists.txt. (Not yet built.)
