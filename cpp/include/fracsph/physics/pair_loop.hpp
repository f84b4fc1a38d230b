#pragma once
// The one pair-loop driver. Every pair term (density summation, pressure + viscosity, later the
// cohesion/adhesion force) is an evaluator run by pair_pass over a NeighborList:
//
//   eval(i, j, rx, ry, rz, r, out_i, out_j)  with r_ij = x_i - x_j, r = |r_ij| < cutoff
//
// writes the pair's contribution to i and to j (D doubles each). The driver sums out_i into i
// and out_j into j, but only into owned members (see neighbor_list.hpp). Each pair is evaluated
// once (half lists) and the reaction is applied to j, so an antisymmetric term conserves
// momentum to round-off by construction. (A full list, below, evaluates each pair from both
// sides: momentum is then conserved to the round-off of the two evaluations.)
//
// Threads: the source loop is split statically; every thread adds into its own buffer and the
// buffers are summed in thread order, so a run with the same thread count is bitwise
// reproducible (no atomics).
//
// Reproducible mode (neighbors.reproducible): a full list (neighbor_list.hpp) gets no reactions,
// so each particle's sum is its own row's, and a canonical row is first cut to its pairs within
// range; every sum then runs over the same pairs in the same order on any rank and thread count.
//
// Vectorisation: a source's list is taken in chunks of kPairChunk. For each chunk the evaluator
// runs over every listed pair, in range or not (the list reaches cutoff + skin), into local
// arrays, and the pairs out of range are multiplied by 0; then the chunk is summed into i and
// scattered to j in list order. The first loop has no branches and no scatter, so the compiler
// vectorises it (gathers of the j fields); the sums are taken in the same order as pair by pair.
// So an evaluator must be branch-free (selects, std::max) and must return finite values for any
// r >= 0 its list holds, also r = 0 and r beyond its support (they are multiplied by 0); out of range it
// costs the evaluation, which is cheaper than a mispredicted branch per pair (the pair-force
// list's shell beyond 2h is a quarter of it). Figures: ARCHITECTURE.md, "The pair-loop driver".
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <omp.h>

#include "fracsph/neighbors/neighbor_list.hpp"

namespace fracsph {

/// Per-thread accumulation buffers for D components over n targets.
template <int D>
class PairAccumulator {
public:
  void reset(std::size_t n, int threads) {
    buffers_.resize(static_cast<std::size_t>(threads));
    for (auto& b : buffers_) b.assign(n * D, 0.0);
  }
  double* thread_buffer(int t) { return buffers_[static_cast<std::size_t>(t)].data(); }
  /// out[c][i] += sum over threads, in thread order.
  void reduce_into(double* const out[D], std::size_t n) const {
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < D; ++c) {
        double s = 0.0;
        for (const auto& b : buffers_) s += b[i * D + c];
        out[c][i] += s;
      }
    }
  }
  /// out[c] = the sum over threads, n entries each (sized and zeroed here).
  void sum_into(std::vector<double> (&out)[D], std::size_t n) const {
    double* dst[D];
    for (int c = 0; c < D; ++c) {
      out[c].assign(n, 0.0);
      dst[c] = out[c].data();
    }
    reduce_into(dst, n);
  }

private:
  std::vector<std::vector<double>> buffers_;
};

struct PairPositions {
  const double* x;
  const double* y;
  const double* z;
};

/// Pairs per chunk of a source's list in pair_pass (the local arrays: 2 D kPairChunk doubles).
constexpr std::uint32_t kPairChunk = 128;

/// Runs `eval` over the pairs of `list` for sources [0, n_sources).
/// acc_i receives source contributions for i < i_owned; acc_j target contributions for j < j_owned.
/// When source and target are the same store, pass the same accumulator for both. The caller
/// resets the accumulators (same thread count) before the pass and reduces them after it.
template <int D, class Eval>
void pair_pass(const NeighborList& list, std::size_t n_sources, PairPositions si, PairPositions sj, double cutoff,
               const Eval& eval, std::size_t i_owned, std::size_t j_owned, PairAccumulator<D>& acc_i,
               PairAccumulator<D>& acc_j) {
  const double rc2 = cutoff * cutoff;
  const int threads = omp_get_max_threads();
  const std::uint32_t* off = list.offset.data();
  const std::uint32_t* idx = list.index.data();
  const bool reactions = !list.full, canonical = list.canonical;
  // A canonical row is cut into a per-thread buffer allocated here (nothing inside the parallel
  // region may throw).
  std::vector<std::vector<std::uint32_t>> cut_rows(canonical ? static_cast<std::size_t>(threads) : 0,
                                                   std::vector<std::uint32_t>(list.longest_row));
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    // A copy per thread: through a reference the compiler must reload the evaluator's fields
    // after every store into the buffers (they might alias); a local copy stays in registers.
    const Eval ev = eval;
    double* bi = acc_i.thread_buffer(t);
    double* bj = acc_j.thread_buffer(t);
    double out_i[D][kPairChunk], out_j[D][kPairChunk];
    std::uint32_t* in_range = canonical ? cut_rows[static_cast<std::size_t>(t)].data() : nullptr;
#pragma omp for schedule(static)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n_sources); ++ii) {
      const auto i = static_cast<std::uint32_t>(ii);
      const double xi = si.x[i], yi = si.y[i], zi = si.z[i];
      const std::uint32_t* pairs = idx + off[i];
      std::uint32_t n_pairs = off[i + 1] - off[i];
      if (canonical) {
        // Reproducible mode: the sum runs over the pairs within range only, so a pair's place in
        // its chunk (vector body or remainder) depends on the neighbourhood alone, not on which
        // particles beyond the cutoff the list also holds (they differ with the list's age and
        // with the ranks' ghost regions). A NaN r2 keeps its pair, as below.
        std::uint32_t kept = 0;
        for (std::uint32_t k = 0; k < n_pairs; ++k) {
          const std::uint32_t j = pairs[k];
          const double rx = xi - sj.x[j], ry = yi - sj.y[j], rz = zi - sj.z[j];
          if (!(rx * rx + ry * ry + rz * rz >= rc2)) in_range[kept++] = j;
        }
        pairs = in_range;
        n_pairs = kept;
      }
      double sum[D] = {};
      for (std::uint32_t begin = 0; begin < n_pairs; begin += kPairChunk) {
        const std::uint32_t n = std::min(kPairChunk, n_pairs - begin);
        const std::uint32_t* row = pairs + begin;
        for (std::uint32_t k = 0; k < n; ++k) {  // vectorised: no branch, no scatter
          const std::uint32_t j = row[k];
          const double rx = xi - sj.x[j], ry = yi - sj.y[j], rz = zi - sj.z[j];
          const double r2 = rx * rx + ry * ry + rz * rz;
          double oi[D], oj[D];
          ev(i, j, rx, ry, rz, std::sqrt(r2), oi, oj);
          // Out of range: times 0 (finite by the evaluator's contract), as `continue` on r2 >= rc2
          // did; a NaN r2 keeps its pair, so NaN propagates to the guard. A multiply, not a
          // select: GCC sinks the evaluator under a select's condition, and a masked gather
          // (inv_m[j]) has no AVX2 form, so the loop stayed scalar on AVX2 (vectorised on AVX-512).
          const double keep = r2 >= rc2 ? 0.0 : 1.0;
          for (int c = 0; c < D; ++c) {
            out_i[c][k] = oi[c] * keep;
            out_j[c][k] = oj[c] * keep;
          }
        }
        for (std::uint32_t k = 0; k < n; ++k) {
          for (int c = 0; c < D; ++c) sum[c] += out_i[c][k];
          const std::uint32_t j = row[k];
          if (reactions && j < j_owned)
            for (int c = 0; c < D; ++c) bj[j * D + c] += out_j[c][k];
        }
      }
      if (i < i_owned)
        for (int c = 0; c < D; ++c) bi[i * D + c] += sum[c];
    }
  }
}

}  // namespace fracsph
