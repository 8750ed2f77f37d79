#include "core/util.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace posebench {
namespace {

TEST(UtilTest, MedianOfOddAndEvenCountsInAnyOrder) {
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);  // the mean of the two middle values
  EXPECT_EQ(Median({-1.0}), -1.0);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(UtilTest, Id06PadsToSixDigits) {
  EXPECT_EQ(Id06(0), "000000");
  EXPECT_EQ(Id06(42), "000042");
  EXPECT_EQ(Id06(999999), "999999");
  EXPECT_EQ(Id06(1234567), "1234567");
}

TEST(UtilTest, DegreesToRadians) {
  EXPECT_DOUBLE_EQ(180 * kDegToRad, std::numbers::pi);
  EXPECT_DOUBLE_EQ(std::sin(30 * kDegToRad), 0.5);
}

}  // namespace
}  // namespace posebench
