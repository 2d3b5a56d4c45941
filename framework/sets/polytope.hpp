#pragma once
// Convex polyhedra in halfspace form {x : H x <= h}.
//
// LPs (support function, emptiness, Chebyshev centre, redundancy, containment) go to GLPK;
// vertex enumeration and convex hulls (vertices, Minkowski sum, affine image) go to cddlib.
// See docs/architecture.md for why each library does what it does.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace pcmpc::sets {

/// Anything whose support function  sigma(d) = max_{x in S} d'x  can be evaluated.
class SupportSet {
 public:
  virtual ~SupportSet() = default;
  virtual Eigen::Index dim() const = 0;
  /// sigma_S(d); +inf when S is unbounded in direction d.
  virtual double support(const Eigen::VectorXd& d) const = 0;
};

/// Default numerical tolerance for membership and containment tests.
inline constexpr double kSetTolerance = 1e-7;

class Polytope : public SupportSet {
 public:
  Polytope() = default;
  /// {x : H x <= h}. Throws ShapeError when H and h disagree.
  Polytope(Eigen::MatrixXd H, Eigen::VectorXd h);

  /// Axis-aligned box lower <= x <= upper (entries may be +-inf).
  static Polytope box(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);
  /// Symmetric box |x_i| <= halfWidth_i.
  static Polytope symmetricBox(const Eigen::VectorXd& halfWidth);
  /// The single point {p}.
  static Polytope point(const Eigen::VectorXd& p);
  /// Convex hull of the columns of V (n x k). Uses cddlib, whose result is checked (every point
  /// inside, bounded); where cddlib's floating point fails, the hull of the points merged within
  /// 1e-9 .. 1e-4 of their extent in scaled coordinates, each facet moved out over every point:
  /// then an outer approximation at most that much larger.
  static Polytope hull(const Eigen::MatrixXd& V);

  Eigen::Index dim() const override { return H_.cols(); }
  Eigen::Index numConstraints() const { return H_.rows(); }
  const Eigen::MatrixXd& H() const { return H_; }
  const Eigen::VectorXd& h() const { return h_; }

  double support(const Eigen::VectorXd& d) const override;
  /// Supports along every row of D (one LP each, one GLPK problem reused).
  Eigen::VectorXd supports(const Eigen::MatrixXd& D) const;

  /// x in this up to an absolute tolerance: distance() <= tol.
  bool contains(const Eigen::VectorXd& x, double tol = kSetTolerance) const;
  /// other subset of this: sigma_other(H_i) - h_i <= tol (1 + |h_i|) for every row i (relative:
  /// the supports come from LPs whose error grows with the set's size).
  bool contains(const Polytope& other, double tol = kSetTolerance) const;
  /// Largest violation max_i (H_i x - h_i), <= 0 inside (in the units of the rows as given).
  double violation(const Eigen::VectorXd& x) const;
  /// Largest signed Euclidean distance of x beyond a facet's hyperplane, max_i (H_i x - h_i) / |H_i|:
  /// <= 0 inside; for a point outside a box it is the largest coordinate excess. The measure of
  /// every membership test and every counted violation.
  double distance(const Eigen::VectorXd& x) const;

  /// True when no x satisfies H x <= h + tol.
  bool isEmpty(double tol = kSetTolerance) const;
  bool isBounded() const;

  struct Ball {
    Eigen::VectorXd centre;
    double radius = 0.0;  ///< negative when the set is empty
  };
  /// Largest inscribed Euclidean ball.
  Ball chebyshevBall() const;

  /// Smallest axis-aligned box containing the set: (lower, upper).
  std::pair<Eigen::VectorXd, Eigen::VectorXd> boundingBox() const;

  Polytope intersect(const Polytope& other) const;
  /// {x : A x + b in this}.
  Polytope preimage(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) const;
  Polytope preimage(const Eigen::MatrixXd& A) const;
  /// {A x + b : x in this}; exact via halfspaces when A is invertible, else via vertices (cddlib).
  Polytope image(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) const;
  Polytope image(const Eigen::MatrixXd& A) const;
  /// Minkowski sum this (+) other, via the hull of pairwise vertex sums (bounded sets only); two
  /// boxes give the box of the summed bounds exactly.
  Polytope minkowskiSum(const Polytope& other) const;
  /// Pontryagin difference this (-) S = {x : H_i x <= h_i - sigma_S(H_i)}.
  Polytope pontryagin(const SupportSet& S) const;
  /// x + this.
  Polytope translate(const Eigen::VectorXd& x) const;
  /// Scaled copy {s x : x in this}, s > 0.
  Polytope scale(double s) const;

  /// Removes rows implied by the others (one LP per row); empty sets are returned unchanged.
  Polytope removeRedundant(double tol = 1e-9) const;
  /// Rows scaled to unit norm; zero rows dropped (or kept if their bound is negative: empty set).
  Polytope normalized() const;

  /// Vertices as columns (cddlib). Throws for unbounded sets. Intended for dim <= 3 (plots).
  Eigen::MatrixXd vertices() const;
  /// Vertices sorted counter-clockwise (dim == 2 only), for drawing.
  Eigen::MatrixXd vertices2dOrdered() const;

  std::string describe() const;

 private:
  Eigen::MatrixXd H_;
  Eigen::VectorXd h_;
  Eigen::VectorXd invNorm_;  ///< 1 / |H_i| (0 for a zero row), for distance()
  bool zeroRows_ = false;    ///< some row of H is 0
};

}  // namespace pcmpc::sets
