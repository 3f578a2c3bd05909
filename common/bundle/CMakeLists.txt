# lodge_bundle: see common/CMakeLists.txt. (Not yet built.)
