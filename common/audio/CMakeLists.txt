# lodge_audio: see common/CMakeLists.txt. (Not yet built.)
