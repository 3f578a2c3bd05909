# lodge_beat: see common/CMakeLists.txt. (Not yet built.)
