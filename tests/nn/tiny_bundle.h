// Test support: the golden tiny models (../shared/golden/tiny_global, tiny_local) as one bundle.
#ifndef LODGE_TESTS_NN_TINY_BUNDLE_H_
#define LODGE_TESTS_NN_TINY_BUNDLE_H_

#include <memory>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::nn_testing {

StatusOr<std::shared_ptr<const bundle::Bundle>> TinyBundle();

}  // namespace lodge::nn_testing

#endif  // LODGE_TESTS_NN_TINY_BUNDLE_H_
