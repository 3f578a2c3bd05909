# lodge_nn: the two LODGE networks in float32 (or bf16 GEMMs); ops -> layers -> models (includes
# run one way: models include layers include ops). See common/nn/models/global_decoder.h.
# GEMM libraries (ops/gemm.h): oneDNN (default; kernels dispatched at run time, single-threaded
# per call through its OpenMP runtime) and Eigen (for `lodge bench --backend`).
find_package(OpenMP REQUIRED)
find_library(LODGE_DNNL_LIBRARY dnnl REQUIRED)                       # Debian libdnnl-dev
lodge_library(NAME nn
  SOURCES
    ops/activations.cc
    ops/attention.cc
    ops/film_residual.cc
    ops/gemm.cc
    ops/intra_op_pool.cc
    ops/layer_norm.cc
    ops/sinusoidal.cc
    ops/softmax.cc
    layers/linear.cc
    layers/rotary.cc
    layers/attention_layer.cc
    layers/encoder_layer.cc
    layers/film_decoder_layer.cc
    models/decoder_core.cc
  PUBLIC_DEPS lodge::base lodge::bundle Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::SLEEF ${LODGE_DNNL_LIBRARY} OpenMP::OpenMP_CXX)
# The softmax kernel gives the same bits at every SIMD level only without FMA contraction.
# The same for the other kernels compiled per SIMD level (layer norm, FiLM residual, rotary).
set_source_files_properties(ops/softmax.cc ops/layer_norm.cc ops/film_residual.cc layers/rotary.cc
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
