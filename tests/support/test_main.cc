// Seeded gtest main: every randomized test draws from TestSeed(), which is fixed unless
// POSEBENCH_TEST_SEED is set, so a failure can be replayed exactly.
#include <cstdio>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  std::printf("posebench test seed: %llu (set POSEBENCH_TEST_SEED to change)\n",
              static_cast<unsigned long long>(posebench::testing::TestSeed()));
  return RUN_ALL_TESTS();
}
