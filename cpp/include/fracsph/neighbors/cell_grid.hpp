#pragma once
// Sparse cell grid: only occupied cells exist, so a 20 cm cube of air with a few thousand
// particles costs what the particles cost, not what the volume would.
//
// Cells are cubes of side `cell` on a global lattice anchored at `origin`. A cell's key packs its
// integer coordinates as (iz << 42) | (iy << 21) | ix (each offset by 2^20), so the three cells
// ix-1, ix, ix+1 of one (iy, iz) column have consecutive keys: a neighbour query is 9 column
// look-ups (binary searches over the sorted keys of occupied cells), each a contiguous run.
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace fracsph {

class CellGrid {
public:
  struct Range {
    std::uint32_t begin, end;
  };  // into order()

  CellGrid() = default;
  /// Bins points (x[i], y[i], z[i]) for i in [0, n).
  void build(const double* x, const double* y, const double* z, std::size_t n, double cell,
             const std::array<double, 3>& origin);

  double cell() const { return cell_; }
  std::size_t cells() const { return keys_.size(); }
  /// Particle indices sorted by cell key; a cell's particles are contiguous.
  const std::vector<std::uint32_t>& order() const { return order_; }
  const std::vector<std::uint64_t>& keys() const { return keys_; }
  /// Cell key of a point; keys of particles within one cell of it are in its 27 neighbours.
  std::uint64_t key_of(double px, double py, double pz) const;
  std::array<std::int64_t, 3> coords_of(double px, double py, double pz) const;
  /// Calls f(Range) for each of the (at most 9) non-empty x-columns around cell coords c.
  template <class F>
  void for_each_neighbor_column(const std::array<std::int64_t, 3>& c, F&& f) const;
  /// Calls f(Range) for each of the (at most 27) non-empty cells around cell coords c. Within one
  /// cell the particle indices are ascending (the grid sorts by key, then index).
  template <class F>
  void for_each_neighbor_cell(const std::array<std::int64_t, 3>& c, F&& f) const;

  static constexpr std::int64_t kOffset = std::int64_t(1) << 20;
  static std::uint64_t pack(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    return (static_cast<std::uint64_t>(iz + kOffset) << 42) | (static_cast<std::uint64_t>(iy + kOffset) << 21) |
           static_cast<std::uint64_t>(ix + kOffset);
  }

private:
  /// f(first, last): the occupied cells [first, last) of each x-column around c (key order).
  template <class F>
  void for_each_neighbor_cell_run(const std::array<std::int64_t, 3>& c, F&& f) const;

  double cell_ = 1.0, inv_cell_ = 1.0;
  std::array<double, 3> origin_{0, 0, 0};
  std::vector<std::uint64_t> keys_;   // sorted keys of occupied cells
  std::vector<std::uint32_t> start_;  // keys_.size() + 1 offsets into order_
  std::vector<std::uint32_t> order_;
};

template <class F>
void CellGrid::for_each_neighbor_cell_run(const std::array<std::int64_t, 3>& c, F&& f) const {
  for (std::int64_t dz = -1; dz <= 1; ++dz) {
    for (std::int64_t dy = -1; dy <= 1; ++dy) {
      const std::uint64_t k_lo = pack(c[0] - 1, c[1] + dy, c[2] + dz);
      const std::uint64_t k_hi = k_lo + 2;
      auto first = static_cast<std::size_t>(std::lower_bound(keys_.begin(), keys_.end(), k_lo) - keys_.begin());
      std::size_t last = first;
      while (last < keys_.size() && keys_[last] <= k_hi) ++last;
      if (last > first) f(first, last);
    }
  }
}

template <class F>
void CellGrid::for_each_neighbor_column(const std::array<std::int64_t, 3>& c, F&& f) const {
  for_each_neighbor_cell_run(c, [&](std::size_t first, std::size_t last) { f(Range{start_[first], start_[last]}); });
}

template <class F>
void CellGrid::for_each_neighbor_cell(const std::array<std::int64_t, 3>& c, F&& f) const {
  for_each_neighbor_cell_run(c, [&](std::size_t first, std::size_t last) {
    for (std::size_t m = first; m < last; ++m) f(Range{start_[m], start_[m + 1]});
  });
}

}  // namespace fracsph
