lodge_test(NAME random_test SOURCES noise_test.cc LIBS lodge::random)
