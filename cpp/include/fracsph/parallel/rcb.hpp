#pragma once
// Recursive coordinate bisection (Berger & Bokhari 1987), the load balancer of the MPI
// decomposition (issue 4): the domain box is cut, recursively, across its longest side at the
// weighted median of the points inside, so that each side receives weight in proportion to the
// number of parts it will hold (P = 5 splits 2 : 3). The cuts form a tree; every point of space
// belongs to exactly one leaf box, so a particle that moves or is inserted anywhere has an owner.
//
// Work weights are the caller's: fluid particles and walls within reach of fluid carry work,
// idle walls none (weight 0), so a part may be large in space and small in work.
#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <vector>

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
  /// Partitions points (3 n coordinates, row-major) with weights (n) into `parts` boxes tiling
  /// `domain`. Points outside the domain are clamped onto it for the cuts.
  RcbPartition(const std::vector<double>& xyz, const std::vector<double>& weight, int parts, const RcbBox& domain)
      : domain_(domain) {
    if (parts < 1) throw std::invalid_argument("RcbPartition: parts must be >= 1");
    const std::size_t n = weight.size();
    if (xyz.size() != 3 * n) throw std::invalid_argument("RcbPartition: xyz must hold 3 coordinates per weight");
    boxes_.resize(static_cast<std::size_t>(parts));
    std::vector<std::uint32_t> idx(n);
    std::iota(idx.begin(), idx.end(), 0u);
    nodes_.reserve(2 * static_cast<std::size_t>(parts));
    build(xyz, weight, idx, 0, n, 0, parts, domain);
    part_weight_.assign(static_cast<std::size_t>(parts), 0.0);
    owner_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      owner_[i] = locate({xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]});
      part_weight_[static_cast<std::size_t>(owner_[i])] += weight[i];
    }
  }

  int parts() const { return static_cast<int>(boxes_.size()); }
  const std::vector<RcbBox>& boxes() const { return boxes_; }
  /// The part of every input point.
  const std::vector<int>& owner() const { return owner_; }
  const std::vector<double>& part_weight() const { return part_weight_; }
  /// max / mean part weight (1 is perfect); 1 when there is no weight at all.
  double imbalance() const {
    const double total = std::accumulate(part_weight_.begin(), part_weight_.end(), 0.0);
    if (!(total > 0.0)) return 1.0;
    return *std::max_element(part_weight_.begin(), part_weight_.end()) / (total / parts());
  }
  /// The part whose box holds p (points outside the domain go to the nearest box by the cuts).
  int locate(const std::array<double, 3>& p) const {
    int node = 0;
    while (nodes_[static_cast<std::size_t>(node)].part < 0) {
      const Node& nd = nodes_[static_cast<std::size_t>(node)];
      node = p[nd.axis] < nd.cut ? nd.left : nd.right;
    }
    return nodes_[static_cast<std::size_t>(node)].part;
  }

private:
  struct Node {
    int axis = 0;
    double cut = 0.0;
    int left = -1, right = -1;
    int part = -1;   // leaf: the part; inner node: -1
  };

  int build(const std::vector<double>& xyz, const std::vector<double>& w, std::vector<std::uint32_t>& idx,
            std::size_t begin, std::size_t end, int first_part, int parts, const RcbBox& box) {
    const int me = static_cast<int>(nodes_.size());
    nodes_.push_back({});
    if (parts == 1) {
      nodes_[static_cast<std::size_t>(me)].part = first_part;
      boxes_[static_cast<std::size_t>(first_part)] = box;
      return me;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (box.upper[a] - box.lower[a] > box.upper[axis] - box.lower[axis]) axis = a;
    const int left_parts = parts / 2;
    auto coord = [&](std::uint32_t i) { return std::clamp(xyz[3 * i + axis], box.lower[axis], box.upper[axis]); };
    std::sort(idx.begin() + static_cast<std::ptrdiff_t>(begin), idx.begin() + static_cast<std::ptrdiff_t>(end),
              [&](std::uint32_t a, std::uint32_t b) { return coord(a) < coord(b) || (coord(a) == coord(b) && a < b); });
    double total = 0.0;
    for (std::size_t k = begin; k < end; ++k) total += w[idx[k]];
    const double target = total * left_parts / parts;
    // The cut: between the last point of the left share and the next point (midway), so points
    // on it are never ambiguous; with no weight, the middle of the box.
    double cut = 0.5 * (box.lower[axis] + box.upper[axis]);
    std::size_t split = begin;
    if (total > 0.0) {
      double acc = 0.0;
      while (split < end && acc + 0.5 * w[idx[split]] < target) acc += w[idx[split++]];
      if (split == begin) cut = box.lower[axis] + 0.5 * (coord(idx[begin]) - box.lower[axis]);
      else if (split == end) cut = coord(idx[end - 1]) + 0.5 * (box.upper[axis] - coord(idx[end - 1]));
      else cut = 0.5 * (coord(idx[split - 1]) + coord(idx[split]));
      // Points on exactly the same coordinate cannot be separated: move them all right.
      while (split > begin && coord(idx[split - 1]) >= cut) --split;
    } else {
      while (split < end && coord(idx[split]) < cut) ++split;
    }
    RcbBox lo = box, hi = box;
    lo.upper[axis] = cut;
    hi.lower[axis] = cut;
    nodes_[static_cast<std::size_t>(me)].axis = axis;
    nodes_[static_cast<std::size_t>(me)].cut = cut;
    const int l = build(xyz, w, idx, begin, split, first_part, left_parts, lo);
    const int r = build(xyz, w, idx, split, end, first_part + left_parts, parts - left_parts, hi);
    nodes_[static_cast<std::size_t>(me)].left = l;
    nodes_[static_cast<std::size_t>(me)].right = r;
    return me;
  }

  RcbBox domain_;
  std::vector<Node> nodes_;
  std::vector<RcbBox> boxes_;
  std::vector<int> owner_;
  std::vector<double> part_weight_;
};

}  // namespace fracsph
