# lodge_diffusion: see common/CMakeLists.txt. (Not yet built.)
