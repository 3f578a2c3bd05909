# lodge_features: see common/CMakeLists.txt. (Not yet built.)
