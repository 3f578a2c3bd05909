# lodge_transport: see common/CMakeLists.txt. (Not yet built.)
