// Unit: framework/hierarchy/stack -- the Theorem 1 count (paper eq. state2): a new plan of a level
// is outside its parent's tube when any of its stages is, not only its first.
//
// Independence. The plans are crafted: the lower plan equals the upper plan's states but for one
// stage t, moved by 1.5 times the tube's half-width along each axis in turn (outside by exactly
// 0.5 half-widths), for every stage of the overlap; and moved by 0.99 times (inside). The expected
// distances are computed here from the box, not by the code under test.
#include <gtest/gtest.h>

#include "hierarchy/stack.hpp"
#include "sets/polytope.hpp"

using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
hierarchy::Plan plan(long k0, int N, double scale) {
  hierarchy::Plan p;
  p.k0 = k0;
  p.z = MatrixXd(2, N + 1);
  for (int i = 0; i <= N; ++i) p.z.col(i) << scale * (10.0 - i), -scale * 0.5 * i;
  p.v = MatrixXd::Zero(1, N);
  return p;
}
}  // namespace

TEST(Theorem1Count, EveryStageOfThePlanIsCheckedNotOnlyTheFirst) {
  const VectorXd hw = (VectorXd(2) << 0.7, 0.3).finished();
  const sets::Polytope E = sets::Polytope::symmetricBox(hw);
  const hierarchy::Plan upper = plan(3, 12, 1.0);  // times 3..15
  VectorXd diff(2);
  const long k = 5;
  const int N = 6;  // the lower plan, times 5..11
  for (int axis = 0; axis < 2; ++axis)
    for (int j = 0; j <= N; ++j) {
      hierarchy::Plan lower;
      lower.k0 = k;
      lower.z = MatrixXd(2, N + 1);
      for (int i = 0; i <= N; ++i) lower.z.col(i) = upper.state(k + i);
      lower.v = MatrixXd::Zero(1, N);
      lower.z(axis, j) += 1.5 * hw(axis);
      const auto [worst, out] = hierarchy::planOutsideTube(lower, upper, E, k, diff);
      EXPECT_TRUE(out) << "stage " << j << ", axis " << axis;
      EXPECT_NEAR(worst, 0.5 * hw(axis), 1e-12) << "stage " << j;
      lower.z(axis, j) -= 0.51 * hw(axis);  // 0.99 half-widths: inside
      const auto [w2, out2] = hierarchy::planOutsideTube(lower, upper, E, k, diff);
      EXPECT_FALSE(out2) << "stage " << j;
      EXPECT_EQ(w2, 0.0);
    }
}

TEST(Theorem1Count, OnlyTheOverlapOfTheTwoPlansIsCompared) {
  const sets::Polytope E = sets::Polytope::symmetricBox(VectorXd::Constant(2, 0.5));
  const hierarchy::Plan upper = plan(0, 4, 1.0);  // times 0..4
  hierarchy::Plan lower = plan(2, 6, 1.0);         // times 2..8
  for (long t = 2; t <= 4; ++t) lower.z.col(t - 2) = upper.state(t);
  lower.z.col(5) += VectorXd::Constant(2, 100.0);  // time 7: beyond the upper plan
  VectorXd diff(2);
  EXPECT_FALSE(hierarchy::planOutsideTube(lower, upper, E, 2, diff).second);
  lower.z(0, 2) += 0.6;  // time 4: the last common stage
  EXPECT_TRUE(hierarchy::planOutsideTube(lower, upper, E, 2, diff).second);
}
