# Benchmarks (LODGE_BUILD_BENCHMARKS). None yet.
