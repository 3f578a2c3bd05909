# lodge_pipeline: see common/CMakeLists.txt. (Not yet built.)
