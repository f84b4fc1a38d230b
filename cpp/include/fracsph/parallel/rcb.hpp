#pragma once
// Recursive coordinate bisection (Berger & Bokhari 1987), the load balancer of the MPI
// decomposition: the domain box is cut, recursively, across its longest side at the weighted
// median of the points inside, so that each side receives weight in proportion to the number of
// parts it will hold (P = 5 splits 2 : 3). The cuts form a tree; every point of space belongs to
// exactly one leaf box, so a particle that moves or is inserted anywhere has an owner.
//
// Distributed: each rank passes its own points; the medians are found by bisection on the cut
// coordinate with one all-reduce per step over the weight below it, so no rank ever holds all
// points. On one rank (the default communicator) the same code runs with identity reductions.
// The tree is broadcast from rank 0 at the end, so every rank has bit-identical cuts.
//
// Work weights are the caller's: fluid particles and walls within reach of fluid carry work,
// idle walls none (weight 0), so a part may be large in space and small in work.
#include <array>
#include <cstdint>
#include <vector>

#include "fracsph/parallel/communicator.hpp"

namespace fracsph {

struct RcbBox {
  std::array<double, 3> lower, upper;
  bool contains(const std::array<double, 3>& p) const {
    for (int a = 0; a < 3; ++a)
      if (!(p[a] >= lower[a] && p[a] < upper[a])) return false;
    return true;
  }
};

class RcbPartition {
public:
  /// One part: the whole domain.
  explicit RcbPartition(const RcbBox& domain);
  /// Partitions points (3 n coordinates, row-major; this rank's) with weights (n) into `parts`
  /// boxes tiling `domain`. Points outside the domain are clamped onto it for the cuts.
  /// Collective over `comm`: every rank calls it with its own points.
  RcbPartition(const std::vector<double>& xyz, const std::vector<double>& weight, int parts, const RcbBox& domain,
               const Communicator& comm = Communicator{});

  int parts() const { return static_cast<int>(boxes_.size()); }
  const std::vector<RcbBox>& boxes() const { return boxes_; }
  /// The part of every input point (this rank's points).
  const std::vector<int>& owner() const { return owner_; }
  /// Weight of every part (summed over ranks), as predicted by the cuts.
  const std::vector<double>& part_weight() const { return part_weight_; }
  /// max / mean part weight (1 is perfect); 1 when there is no weight at all.
  double imbalance() const;
  /// The part whose box holds p (points outside the domain go to the nearest box by the cuts).
  int locate(const std::array<double, 3>& p) const;
  /// Parts whose box overlaps the cube of half-side `radius` around p (appended to `out`, in
  /// ascending order): the ranks that need a ghost of a particle at p.
  void parts_near(const std::array<double, 3>& p, double radius, std::vector<int>& out) const;
  /// The tree as numbers (for checkpoints), and its restoration.
  std::vector<double> serialize() const;
  static RcbPartition deserialize(const std::vector<double>& v, const RcbBox& domain);

private:
  struct Node {
    int axis = 0;
    double cut = 0.0;
    int left = -1, right = -1;
    int part = -1;  // leaf: the part; inner node: -1
  };
  RcbPartition() = default;
  int build(const std::vector<double>& xyz, const std::vector<double>& w, std::vector<std::uint32_t>& idx,
            std::size_t begin, std::size_t end, int first_part, int parts, const RcbBox& box, const Communicator& comm);
  void boxes_from_tree(int node, const RcbBox& box);

  RcbBox domain_{};
  std::vector<Node> nodes_;
  std::vector<RcbBox> boxes_;
  std::vector<int> owner_;
  std::vector<double> part_weight_;
};

}  // namespace fracsph
