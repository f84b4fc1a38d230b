#include "fracsph/parallel/rcb.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace fracsph {

RcbPartition::RcbPartition(const RcbBox& domain) : domain_(domain) {
  nodes_.push_back({});
  nodes_[0].part = 0;
  boxes_.push_back(domain);
  part_weight_.assign(1, 0.0);
}

RcbPartition::RcbPartition(const std::vector<double>& xyz, const std::vector<double>& weight, int parts,
                           const RcbBox& domain, const Communicator& comm)
    : domain_(domain) {
  if (parts < 1) throw std::invalid_argument("RcbPartition: parts must be >= 1");
  const std::size_t n = weight.size();
  if (xyz.size() != 3 * n) throw std::invalid_argument("RcbPartition: xyz must hold 3 coordinates per weight");
  std::vector<std::uint32_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0u);
  nodes_.reserve(2 * static_cast<std::size_t>(parts));
  build(xyz, weight, idx, 0, n, 0, parts, domain, comm);
  // One tree everywhere: rank 0's (the reductions agree on every rank in practice; this makes it
  // a guarantee, so no particle can be claimed by two ranks or by none).
  if (comm.size() > 1) {
    std::vector<double> tree = serialize();
    comm.broadcast(tree, 0);
    *this = deserialize(tree, domain);
  } else {
    boxes_.assign(static_cast<std::size_t>(parts), domain);
    boxes_from_tree(0, domain);
  }
  part_weight_.assign(static_cast<std::size_t>(parts), 0.0);
  owner_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    owner_[i] = locate({xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]});
    part_weight_[static_cast<std::size_t>(owner_[i])] += weight[i];
  }
  comm.sum_in_place(part_weight_);
}

double RcbPartition::imbalance() const {
  const double total = std::accumulate(part_weight_.begin(), part_weight_.end(), 0.0);
  if (!(total > 0.0)) return 1.0;
  return *std::max_element(part_weight_.begin(), part_weight_.end()) / (total / parts());
}

int RcbPartition::locate(const std::array<double, 3>& p) const {
  int node = 0;
  while (nodes_[static_cast<std::size_t>(node)].part < 0) {
    const Node& nd = nodes_[static_cast<std::size_t>(node)];
    node = p[nd.axis] < nd.cut ? nd.left : nd.right;
  }
  return nodes_[static_cast<std::size_t>(node)].part;
}

void RcbPartition::parts_near(const std::array<double, 3>& p, double radius, std::vector<int>& out) const {
  // Depth-first, left before right: leaves come out in ascending part order.
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& nd = nodes_[static_cast<std::size_t>(stack[--top])];
    if (nd.part >= 0) {
      out.push_back(nd.part);
      continue;
    }
    const bool right = p[nd.axis] + radius >= nd.cut, left = p[nd.axis] - radius < nd.cut;
    if (right) stack[top++] = nd.right;  // pushed first, popped after the left subtree
    if (left) stack[top++] = nd.left;
  }
}

std::vector<double> RcbPartition::serialize() const {
  std::vector<double> v;
  v.reserve(1 + 5 * nodes_.size());
  v.push_back(static_cast<double>(nodes_.size()));
  for (const Node& nd : nodes_)
    v.insert(v.end(), {double(nd.axis), nd.cut, double(nd.left), double(nd.right), double(nd.part)});
  return v;
}

RcbPartition RcbPartition::deserialize(const std::vector<double>& v, const RcbBox& domain) {
  if (v.empty() || v.size() != 1 + 5 * static_cast<std::size_t>(v[0]))
    throw std::invalid_argument("RcbPartition::deserialize: malformed tree");
  RcbPartition p;
  p.domain_ = domain;
  const auto n = static_cast<std::size_t>(v[0]);
  int leaves = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double* e = &v[1 + 5 * k];
    p.nodes_.push_back(
        {static_cast<int>(e[0]), e[1], static_cast<int>(e[2]), static_cast<int>(e[3]), static_cast<int>(e[4])});
    leaves += p.nodes_.back().part >= 0;
  }
  p.boxes_.assign(static_cast<std::size_t>(leaves), domain);
  p.boxes_from_tree(0, domain);
  p.part_weight_.assign(static_cast<std::size_t>(leaves), 0.0);
  return p;
}

void RcbPartition::boxes_from_tree(int node, const RcbBox& box) {
  const Node& nd = nodes_[static_cast<std::size_t>(node)];
  if (nd.part >= 0) {
    boxes_[static_cast<std::size_t>(nd.part)] = box;
    return;
  }
  RcbBox lo = box, hi = box;
  lo.upper[nd.axis] = nd.cut;
  hi.lower[nd.axis] = nd.cut;
  boxes_from_tree(nd.left, lo);
  boxes_from_tree(nd.right, hi);
}

int RcbPartition::build(const std::vector<double>& xyz, const std::vector<double>& w, std::vector<std::uint32_t>& idx,
                        std::size_t begin, std::size_t end, int first_part, int parts, const RcbBox& box,
                        const Communicator& comm) {
  // Every rank walks the same tree (its shape depends on `parts` only) and calls the same
  // reductions at every node, with or without points of its own inside it.
  const int me = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  if (parts == 1) {
    nodes_[static_cast<std::size_t>(me)].part = first_part;
    return me;
  }
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (box.upper[a] - box.lower[a] > box.upper[axis] - box.lower[axis]) axis = a;
  const int left_parts = parts / 2;
  const double lower = box.lower[axis], upper = box.upper[axis];
  auto coord = [&](std::uint32_t i) { return std::clamp(xyz[3 * i + axis], lower, upper); };
  const auto b = idx.begin() + static_cast<std::ptrdiff_t>(begin), e = idx.begin() + static_cast<std::ptrdiff_t>(end);
  std::sort(b, e,
            [&](std::uint32_t p, std::uint32_t q) { return coord(p) < coord(q) || (coord(p) == coord(q) && p < q); });
  const std::size_t n = end - begin;
  std::vector<double> c(n), cum(n + 1, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    c[k] = coord(idx[begin + k]);
    cum[k + 1] = cum[k] + w[idx[begin + k]];
  }
  // Local weight at or below / strictly below a coordinate, by binary search on the sorted run.
  auto le = [&](double x) {
    return cum[static_cast<std::size_t>(std::upper_bound(c.begin(), c.end(), x) - c.begin())];
  };
  auto lt = [&](double x) {
    return cum[static_cast<std::size_t>(std::lower_bound(c.begin(), c.end(), x) - c.begin())];
  };
  const double inf = std::numeric_limits<double>::infinity();
  const double total = comm.sum(cum[n]);
  const double target = total * left_parts / parts;
  double cut = 0.5 * (lower + upper);
  if (total > 0.0) {
    // q: the coordinate at which the global weight at-or-below first reaches the target.
    double q = lower;
    if (comm.sum(le(lower)) < target) {
      double lo = lower, hi = upper;  // W(<= lo) < target <= W(<= hi)
      const double tol = 1e-12 * (upper - lower);
      while (hi - lo > tol) {
        const double mid = 0.5 * (lo + hi);
        if (!(mid > lo && mid < hi)) break;
        (comm.sum(le(mid)) >= target ? hi : lo) = mid;
      }
      const auto above = std::upper_bound(c.begin(), c.end(), lo);
      q = comm.min(above == c.end() ? inf : *above);
      if (!std::isfinite(q)) q = hi;
    }
    // The points on q's plane go to the side that lands closer to the target; the cut lies
    // midway to the next coordinate, so no point sits on it.
    std::vector<double> at{lt(q), le(q)};
    comm.sum_in_place(at);
    if (at[1] - target < target - at[0]) {
      const auto next = std::upper_bound(c.begin(), c.end(), q);
      const double nx = comm.min(next == c.end() ? inf : *next);
      cut = 0.5 * (q + (std::isfinite(nx) ? nx : upper));
    } else {
      const auto first = std::lower_bound(c.begin(), c.end(), q);
      const double pv = comm.max(first == c.begin() ? -inf : *(first - 1));
      cut = 0.5 * ((std::isfinite(pv) ? pv : lower) + q);
    }
  }
  const std::size_t split = begin + static_cast<std::size_t>(std::lower_bound(c.begin(), c.end(), cut) - c.begin());
  RcbBox lo_box = box, hi_box = box;
  lo_box.upper[axis] = cut;
  hi_box.lower[axis] = cut;
  nodes_[static_cast<std::size_t>(me)].axis = axis;
  nodes_[static_cast<std::size_t>(me)].cut = cut;
  const int l = build(xyz, w, idx, begin, split, first_part, left_parts, lo_box, comm);
  const int r = build(xyz, w, idx, split, end, first_part + left_parts, parts - left_parts, hi_box, comm);
  nodes_[static_cast<std::size_t>(me)].left = l;
  nodes_[static_cast<std::size_t>(me)].right = r;
  return me;
}

}  // namespace fracsph
