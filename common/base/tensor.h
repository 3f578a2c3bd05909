// Eigen aliases shared by every numerical module. PyTorch, safetensors and .npy are row-major;
// so are these. An nn.Linear weight [out, in] is applied as y = x * W^T + b.
#ifndef LODGE_COMMON_BASE_TENSOR_H_
#define LODGE_COMMON_BASE_TENSOR_H_

#include <Eigen/Core>

namespace lodge {

using MatrixRM = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixRMd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixMap = Eigen::Map<MatrixRM>;
using ConstMatrixMap = Eigen::Map<const MatrixRM>;
using VectorF = Eigen::VectorXf;
using RowVectorF = Eigen::RowVectorXf;
using ConstVectorMap = Eigen::Map<const Eigen::VectorXf>;
using ConstRowVectorMap = Eigen::Map<const Eigen::RowVectorXf>;

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_TENSOR_H_
