// Unit: framework/sets/polytope -- halfspace polytopes, checked against vertex brute force.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <functional>
#include <random>

#include "sets/polytope.hpp"
#include "util/error.hpp"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using pcmpc::sets::Polytope;

namespace {
// Independent vertex enumeration: every n-subset of facets, solved and kept when feasible.
MatrixXd bruteVertices(const Polytope& P) {
  const int n = static_cast<int>(P.dim()), m = static_cast<int>(P.numConstraints());
  std::vector<VectorXd> out;
  std::vector<int> idx(static_cast<size_t>(n));
  std::function<void(int, int)> rec = [&](int start, int depth) {
    if (depth == n) {
      MatrixXd M(n, n);
      VectorXd b(n);
      for (int i = 0; i < n; ++i) {
        M.row(i) = P.H().row(idx[static_cast<size_t>(i)]);
        b(i) = P.h()(idx[static_cast<size_t>(i)]);
      }
      Eigen::FullPivLU<MatrixXd> lu(M);
      if (!lu.isInvertible()) return;
      const VectorXd x = lu.solve(b);
      if ((P.H() * x - P.h()).maxCoeff() > 1e-8) return;
      for (auto& v : out)
        if ((v - x).norm() < 1e-8) return;
      out.push_back(x);
      return;
    }
    for (int i = start; i < m; ++i) {
      idx[static_cast<size_t>(depth)] = i;
      rec(i + 1, depth + 1);
    }
  };
  rec(0, 0);
  MatrixXd V(n, static_cast<int>(out.size()));
  for (size_t j = 0; j < out.size(); ++j) V.col(static_cast<int>(j)) = out[j];
  return V;
}

// A random polytope containing the origin: k random unit normals at random distances.
Polytope randomPolytope(std::mt19937& rng, int n, int k) {
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0.5, 2.0);
  MatrixXd H(k + 2 * n, n);
  VectorXd h(k + 2 * n);
  for (int i = 0; i < k; ++i) {
    VectorXd a = VectorXd::NullaryExpr(n, [&] { return nd(rng); });
    H.row(i) = a.normalized().transpose();
    h(i) = ud(rng);
  }
  // a bounding box keeps every sample bounded
  H.bottomRows(2 * n) << MatrixXd::Identity(n, n), -MatrixXd::Identity(n, n);
  h.tail(2 * n).setConstant(3.0);
  return Polytope(H, h);
}

double bruteSupport(const MatrixXd& V, const VectorXd& d) { return (d.transpose() * V).maxCoeff(); }
}  // namespace

TEST(Polytope, BoxConstructorMembershipAndSupport) {
  const Polytope B = Polytope::box((VectorXd(2) << -1, -2).finished(), (VectorXd(2) << 3, 4).finished());
  EXPECT_TRUE(B.contains((VectorXd(2) << 0, 0).finished()));
  EXPECT_TRUE(B.contains((VectorXd(2) << 3, 4).finished()));
  EXPECT_FALSE(B.contains((VectorXd(2) << 3.01, 0).finished()));
  EXPECT_NEAR(B.support((VectorXd(2) << 1, 1).finished()), 7.0, 1e-9);
  EXPECT_NEAR(B.support((VectorXd(2) << -1, 0).finished()), 1.0, 1e-9);
  const auto bb = B.boundingBox();
  EXPECT_NEAR(bb.first(1), -2.0, 1e-9);
  EXPECT_NEAR(bb.second(0), 3.0, 1e-9);
  EXPECT_THROW(Polytope::box((VectorXd(1) << 1).finished(), (VectorXd(1) << 0).finished()), pcmpc::Error);
  EXPECT_THROW(Polytope(MatrixXd::Zero(3, 2), VectorXd::Zero(2)), pcmpc::ShapeError);
}

TEST(Polytope, VerticesAgreeWithBruteForceInTwoAndThreeDimensions) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 2 + trial % 2;
    const Polytope P = randomPolytope(rng, n, 6 + trial % 5);
    const MatrixXd V = P.vertices(), Vb = bruteVertices(P);
    ASSERT_EQ(V.cols(), Vb.cols()) << "trial " << trial;
    for (int j = 0; j < V.cols(); ++j) {
      double best = 1e9;
      for (int k = 0; k < Vb.cols(); ++k) best = std::min(best, (V.col(j) - Vb.col(k)).norm());
      EXPECT_LT(best, 1e-7);
    }
  }
}

TEST(Polytope, SupportFunctionAgreesWithVertexMaximum) {
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 2;
    const Polytope P = randomPolytope(rng, n, 8);
    const MatrixXd V = bruteVertices(P);
    for (int k = 0; k < 10; ++k) {
      const VectorXd d = VectorXd::NullaryExpr(n, [&] { return nd(rng); });
      EXPECT_NEAR(P.support(d), bruteSupport(V, d), 1e-8);
    }
  }
}

TEST(Polytope, MinkowskiSumAgreesWithPairwiseVertexSums) {
  std::mt19937 rng(17);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 2;
    const Polytope P = randomPolytope(rng, n, 5), Q = randomPolytope(rng, n, 4);
    const Polytope S = P.minkowskiSum(Q);
    const MatrixXd VP = bruteVertices(P), VQ = bruteVertices(Q);
    for (int k = 0; k < 10; ++k) {
      const VectorXd d = VectorXd::NullaryExpr(n, [&] { return nd(rng); });
      // sigma_{P+Q} = sigma_P + sigma_Q, each from brute-force vertices
      EXPECT_NEAR(S.support(d), bruteSupport(VP, d) + bruteSupport(VQ, d), 1e-7);
    }
  }
}

TEST(Polytope, PontryaginDifferenceMembershipByBruteForce) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> ud(-3, 3);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = 2 + trial % 2;
    const Polytope P = randomPolytope(rng, n, 6);
    const Polytope Q = randomPolytope(rng, n, 5).scale(0.2);
    const Polytope D = P.pontryagin(Q);
    const MatrixXd VQ = bruteVertices(Q);
    for (int k = 0; k < 200; ++k) {
      const VectorXd x = VectorXd::NullaryExpr(n, [&] { return ud(rng); });
      bool allIn = true;  // x in P (-) Q  iff  x + q in P for every vertex q of Q
      for (int j = 0; j < VQ.cols(); ++j) allIn = allIn && P.contains(VectorXd(x + VQ.col(j)), 1e-9);
      const double margin = std::abs(D.violation(x));
      if (margin > 1e-6) {
        EXPECT_EQ(D.contains(x), allIn) << "trial " << trial;
      }
    }
    // (P (-) Q) (+) Q subset P
    EXPECT_TRUE(P.contains(D.minkowskiSum(Q), 1e-7));
  }
}

TEST(Polytope, DifferenceOfASetWithItselfIsTheOrigin) {
  std::mt19937 rng(29);
  const Polytope P = randomPolytope(rng, 2, 7);
  const Polytope Z = P.pontryagin(P);
  EXPECT_FALSE(Z.isEmpty());
  EXPECT_TRUE(Z.contains(VectorXd::Zero(2)));
  const auto bb = Z.boundingBox();
  EXPECT_LT(bb.first.cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(bb.second.cwiseAbs().maxCoeff(), 1e-7);
}

TEST(Polytope, EmptinessChebyshevAndRedundancy) {
  const Polytope B = Polytope::symmetricBox(VectorXd::Constant(2, 2.0));
  const auto ball = B.chebyshevBall();
  EXPECT_NEAR(ball.radius, 2.0, 1e-9);
  EXPECT_LT(ball.centre.norm(), 1e-9);
  const Polytope shifted = B.translate((VectorXd(2) << 10, 0).finished());
  EXPECT_TRUE(B.intersect(shifted).isEmpty());
  EXPECT_FALSE(B.intersect(B.translate((VectorXd(2) << 3, 0).finished())).isEmpty());
  // add redundant rows: x1 + x2 <= 10, a duplicate facet
  MatrixXd H(6, 2);
  VectorXd h(6);
  H << B.H(), (MatrixXd(2, 2) << 1, 1, 2, 0).finished();
  h << B.h(), 10, 4;
  const Polytope R = Polytope(H, h).removeRedundant();
  EXPECT_EQ(R.numConstraints(), 4);
  EXPECT_TRUE(R.contains(B) && B.contains(R));
  EXPECT_FALSE(B.contains(B.scale(1.1)));
  EXPECT_TRUE(B.contains(B.scale(0.9)));
}

TEST(Polytope, AffineImageAndPreimage) {
  const Polytope B = Polytope::symmetricBox(VectorXd::Ones(2));
  const MatrixXd A = (MatrixXd(2, 2) << 1, 1, 0, 1).finished();
  const VectorXd b = (VectorXd(2) << 1, 2).finished();
  const Polytope I = B.image(A, b);
  const MatrixXd V = bruteVertices(B);
  for (int j = 0; j < V.cols(); ++j) EXPECT_TRUE(I.contains(VectorXd(A * V.col(j) + b)));
  EXPECT_NEAR(I.support(VectorXd::Unit(2, 0)), 3.0, 1e-9);
  // singular map: projection onto the first axis scaled
  const MatrixXd S = (MatrixXd(2, 2) << 1, 1, 0, 0).finished();
  const Polytope Is = B.image(S);
  EXPECT_NEAR(Is.support(VectorXd::Unit(2, 0)), 2.0, 1e-9);
  EXPECT_NEAR(Is.support(VectorXd::Unit(2, 1)), 0.0, 1e-9);
  const Polytope Pre = I.preimage(A, b);
  EXPECT_TRUE(Pre.contains(B) && B.contains(Pre));
}

TEST(Polytope, HullOfPointsAndOrderedVertices) {
  MatrixXd pts(2, 5);
  pts << 0, 1, 1, 0, 0.5, 0, 0, 1, 1, 0.5;
  const Polytope H = Polytope::hull(pts);
  EXPECT_EQ(H.removeRedundant().numConstraints(), 4);
  const MatrixXd V = H.vertices2dOrdered();
  EXPECT_EQ(V.cols(), 4);
  EXPECT_THROW(Polytope::box(VectorXd::Constant(2, -1), VectorXd::Constant(2, std::numeric_limits<double>::infinity())).vertices(),
               pcmpc::Error);
}

// distance() is max_i (H_i x - h_i) / |H_i| over the nonzero rows (a zero row with a negative
// bound: +inf), checked row by row against that definition, on sets of more than one chunk of
// rows (the implementation works in chunks of 64) and with unnormalised rows.
TEST(Polytope, DistanceIsTheLargestScaledExcessOverTheFacets) {
  std::mt19937 rng(11);
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> scale(0.1, 10.0);
  for (int n : {1, 2, 3, 7}) {
    for (int k : {1, 5, 63, 64, 65, 200}) {
      MatrixXd H = MatrixXd::NullaryExpr(k, n, [&] { return nd(rng); });
      for (int i = 0; i < k; ++i) H.row(i) *= scale(rng);  // rows of very different norms
      const VectorXd h = VectorXd::NullaryExpr(k, [&] { return nd(rng); });
      const Polytope P(H, h);
      for (int trial = 0; trial < 20; ++trial) {
        const VectorXd x = 3.0 * VectorXd::NullaryExpr(n, [&] { return nd(rng); });
        double ref = -std::numeric_limits<double>::infinity();
        for (int i = 0; i < k; ++i) ref = std::max(ref, (H.row(i).dot(x) - h(i)) / H.row(i).norm());
        EXPECT_NEAR(P.distance(x), ref, 1e-12 * (1.0 + std::abs(ref))) << "n " << n << " k " << k;
        EXPECT_EQ(P.contains(x, 0.0), ref <= 0.0) << "n " << n << " k " << k;
      }
    }
  }
  // zero rows: ignored with a nonnegative bound, +inf (an empty set) with a negative one
  MatrixXd H(3, 2);
  H << 1, 0, 0, 0, 0, 2;
  const VectorXd x = (VectorXd(2) << 0.5, -1.0).finished();
  EXPECT_NEAR(Polytope(H, (VectorXd(3) << 1, 0, 1).finished()).distance(x), -0.5, 1e-15);
  EXPECT_EQ(Polytope(H, (VectorXd(3) << 1, -1, 1).finished()).distance(x), std::numeric_limits<double>::infinity());
}

// A 4-D box of half-widths ~1e-3 plus one of 1e-8 (a disturbance box enlarged by a sampled model
// error, the cart-pole's W (+) R): 256 points in clusters of 16 a round-off apart, with axes of
// different scales. cddlib's floating point returned facets that did not bound the points
// ("W must be bounded" downstream) or failed. The sum is the box of the summed bounds, and the
// hull of the 256 points is that box too, whichever way it is computed.
TEST(Polytope, HullAndSumOfBoxesOfVeryDifferentSizesAreTheBoxOfTheSums) {
  const VectorXd w = (VectorXd(4) << 1e-3, 1e-3, 2e-3, 5e-4).finished();
  const VectorXd r = (VectorXd(4) << 1.2e-8, 3e-9, 2.5e-8, 1e-8).finished();
  const Polytope W = Polytope::symmetricBox(w), R = Polytope::symmetricBox(r);
  const Polytope sum = W.minkowskiSum(R);
  const auto bb = sum.boundingBox();
  EXPECT_LE((bb.second - (w + r)).lpNorm<Eigen::Infinity>(), 1e-15);
  EXPECT_LE((bb.first + (w + r)).lpNorm<Eigen::Infinity>(), 1e-15);
  EXPECT_EQ(sum.numConstraints(), 8);
  // the hull of every vertex sum, through cddlib
  const MatrixXd VW = W.vertices(), VR = R.vertices();
  ASSERT_EQ(VW.cols(), 16);
  ASSERT_EQ(VR.cols(), 16);
  MatrixXd S(4, 256);
  for (Eigen::Index i = 0; i < 16; ++i)
    for (Eigen::Index j = 0; j < 16; ++j) S.col(i * 16 + j) = VW.col(i) + VR.col(j);
  const Polytope H = Polytope::hull(S);
  ASSERT_TRUE(H.isBounded());
  for (Eigen::Index j = 0; j < S.cols(); ++j) EXPECT_LE(H.violation(S.col(j)), 1e-12) << j;
  const auto hb = H.boundingBox();
  EXPECT_LE((hb.second - (w + r)).lpNorm<Eigen::Infinity>(), 1e-12);
  EXPECT_LE((hb.first + (w + r)).lpNorm<Eigen::Infinity>(), 1e-12);
  // a box and a non-box: by vertices, as before (a diamond plus a square is an octagon)
  const Polytope diamond = Polytope::hull((MatrixXd(2, 4) << 1, 0, -1, 0, 0, 1, 0, -1).finished());
  const Polytope oct = diamond.minkowskiSum(Polytope::symmetricBox(VectorXd::Constant(2, 0.25)));
  EXPECT_EQ(oct.removeRedundant().numConstraints(), 8);
  EXPECT_NEAR(oct.support((VectorXd(2) << 1, 1).finished()), 1.5, 1e-12);
}
