# lodge_chroma: see common/CMakeLists.txt. (Not yet built.)
