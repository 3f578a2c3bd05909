lodge_library(NAME test_util SOURCES test_util.cc conditioning.cc PUBLIC_DEPS lodge::base GTest::gtest)
target_compile_definitions(lodge_test_util PUBLIC LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
