#include "fracsph/parallel/halo.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

RcbBox domain_box(const DomainParams& domain) { return {domain.lower, domain.upper}; }

void Halo::build(ParticleStore& s, const DomainParams& domain, const RcbPartition& partition, double cutoff,
                 const Communicator& comm) {
  s.clear_ghosts();
  const int P = comm.size(), me = comm.rank();
  send_index_.assign(static_cast<std::size_t>(P), {});
  send_map_.assign(static_cast<std::size_t>(P), {});
  const auto len = domain.length();
  // Per axis, the maps an image may apply on it: the periodic shifts k L (|k| up to what the
  // cutoff spans; k = 0 is the identity), then the reflections in the mirror planes, x' = 2c - x.
  struct AxisMap {
    double sign, shift;
    bool identity;
  };
  std::vector<AxisMap> axis_maps[3];
  for (int a = 0; a < 3; ++a) {
    const int images = domain.periodic[a] ? static_cast<int>(std::ceil(cutoff / len[a])) : 0;
    for (int k = -images; k <= images; ++k) axis_maps[a].push_back({1.0, k * len[a], k == 0});
    if (domain.symmetry_lower[a]) axis_maps[a].push_back({-1.0, 2.0 * domain.lower[a], false});
    if (domain.symmetry_upper[a]) axis_maps[a].push_back({-1.0, 2.0 * domain.upper[a], false});
  }
  const std::vector<double>* coord[3] = {&s.x, &s.y, &s.z};
  std::vector<int> near;
  const std::size_t n = s.n_owned();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t kx = 0; kx < axis_maps[0].size(); ++kx)
      for (std::size_t ky = 0; ky < axis_maps[1].size(); ++ky)
        for (std::size_t kz = 0; kz < axis_maps[2].size(); ++kz) {
          const std::size_t k[3] = {kx, ky, kz};
          ImageMap map;
          std::array<double, 3> at{0, 0, 0};
          bool inside = true, image = false;
          for (int a = 0; a < 3; ++a) {
            const AxisMap& m = axis_maps[a][k[a]];
            map.sign[a] = m.sign;
            map.shift[a] = m.shift;
            at[a] = map.position(a, (*coord[a])[i]);
            image = image || !m.identity;
            // An image is kept only where it lands within the cutoff of the box.
            if (!m.identity && !(at[a] >= domain.lower[a] - cutoff && at[a] < domain.upper[a] + cutoff)) inside = false;
          }
          if (!inside) continue;
          near.clear();
          if (P == 1)
            near.push_back(0);
          else
            partition.parts_near(at, cutoff, near);
          for (int r : near) {
            if (r == me) {
              if (image) s.add_ghost(static_cast<std::uint32_t>(i), map);
            } else {
              send_index_[static_cast<std::size_t>(r)].push_back(static_cast<std::uint32_t>(i));
              send_map_[static_cast<std::size_t>(r)].push_back(map);
            }
          }
        }
  }
  remote_ = 0;
  recv_begin_.assign(static_cast<std::size_t>(P), s.size());
  recv_count_.assign(static_cast<std::size_t>(P), 0);
  if (P == 1) return;
  const std::size_t rec = ParticleStore::packed_size();
  std::vector<std::vector<double>> send(static_cast<std::size_t>(P)), recv;
  for (std::size_t r = 0; r < send.size(); ++r) {
    send[r].reserve(send_index_[r].size() * rec);
    for (std::size_t e = 0; e < send_index_[r].size(); ++e) s.pack(send_index_[r][e], send_map_[r][e], send[r]);
  }
  comm.exchange(send, recv);
  for (std::size_t r = 0; r < recv.size(); ++r) {
    recv_begin_[r] = s.size();
    recv_count_[r] = recv[r].size() / rec;
    for (std::size_t k = 0; k < recv_count_[r]; ++k) s.append_packed(&recv[r][k * rec], true);
    remote_ += recv_count_[r];
  }
}

std::size_t Halo::sent_copies() const {
  std::size_t n = 0;
  for (const auto& v : send_index_) n += v.size();
  return n;
}

void Halo::forward(ParticleStore& s, const Communicator& comm, unsigned flag) const {
  s.forward(flag);  // local ghosts (images), through their maps
  const std::size_t P = send_index_.size();
  if (P <= 1) return;
  const std::size_t K = ParticleStore::forwarded_size(flag);
  std::vector<std::vector<double>> send(P), recv(P);
  for (std::size_t r = 0; r < P; ++r) {
    send[r].resize(send_index_[r].size() * K);
    for (std::size_t e = 0; e < send_index_[r].size(); ++e)
      s.pack_forwarded(send_index_[r][e], send_map_[r][e], flag, &send[r][K * e]);
    recv[r].resize(recv_count_[r] * K);
  }
  comm.exchange(send, recv, true);
  for (std::size_t r = 0; r < P; ++r)
    for (std::size_t k = 0; k < recv_count_[r]; ++k) s.unpack_forwarded(recv_begin_[r] + k, flag, &recv[r][K * k]);
}

void build_image_ghosts(ParticleStore& s, const DomainParams& domain, double cutoff) {
  Halo halo;
  halo.build(s, domain, RcbPartition(domain_box(domain)), cutoff, Communicator{});
}

void fold_into_domain(ParticleStore& s, const DomainParams& domain) {
  const auto len = domain.length();
  std::vector<double>* coord[3] = {&s.x, &s.y, &s.z};
  for (int a = 0; a < 3; ++a) {
    auto& c = *coord[a];
    if (domain.periodic[a]) {
      for (std::size_t i = 0; i < s.n_owned(); ++i) {
        if (c[i] < domain.lower[a] || c[i] >= domain.upper[a]) {
          double w = domain.lower[a] + std::fmod(c[i] - domain.lower[a], len[a]);
          if (w < domain.lower[a]) w += len[a];
          if (w >= domain.upper[a]) w -= len[a];
          c[i] = w;
        }
      }
      continue;
    }
    if (!domain.symmetry_lower[a] && !domain.symmetry_upper[a]) continue;
    // A particle beyond a mirror plane and its image inside have swapped roles: it becomes its
    // image (position reflected, and the normal component of every vector field flipped).
    std::vector<double>* vectors[] = {&s.vx, &s.vy, &s.vz, &s.vex, &s.vey, &s.vez, &s.ax, &s.ay, &s.az};
    for (std::size_t i = 0; i < s.n_owned(); ++i) {
      double plane;
      if (domain.symmetry_lower[a] && c[i] < domain.lower[a])
        plane = domain.lower[a];
      else if (domain.symmetry_upper[a] && c[i] > domain.upper[a])
        plane = domain.upper[a];
      else
        continue;
      c[i] = 2.0 * plane - c[i];
      for (int k = 0; k < 3; ++k) (*vectors[3 * k + a])[i] = -(*vectors[3 * k + a])[i];
    }
  }
}

std::size_t migrate(ParticleStore& s, const RcbPartition& partition, const Communicator& comm) {
  s.clear_ghosts();
  const int P = comm.size(), me = comm.rank();
  if (P == 1) return 0;
  std::vector<std::vector<double>> send(static_cast<std::size_t>(P)), recv;
  std::vector<char> leaving(s.n_owned(), 0);
  std::size_t left = 0;
  for (std::size_t i = 0; i < s.n_owned(); ++i) {
    const int r = partition.locate({s.x[i], s.y[i], s.z[i]});
    if (r == me) continue;
    s.pack(i, ImageMap{}, send[static_cast<std::size_t>(r)]);
    leaving[i] = 1;
    ++left;
  }
  s.remove_if(leaving);
  comm.exchange(send, recv);
  const std::size_t rec = ParticleStore::packed_size();
  for (const auto& buf : recv)
    for (std::size_t k = 0; k < buf.size() / rec; ++k) s.append_packed(&buf[k * rec], false);
  return left;
}

ParticleStore gather_owned(const ParticleStore& s, const Communicator& comm, int root, bool by_id,
                           std::vector<std::int64_t>* counts) {
  ParticleStore out;
  const std::size_t rec = ParticleStore::packed_size();
  std::vector<double> mine;
  std::vector<std::int64_t> c;
  if (comm.size() == 1) {
    out = s;
    out.clear_ghosts();
    c.assign(1, static_cast<std::int64_t>(s.n_owned()));
  } else {
    mine.reserve(s.n_owned() * rec);
    for (std::size_t i = 0; i < s.n_owned(); ++i) s.pack(i, ImageMap{}, mine);
    const std::vector<double> all = comm.gather(mine, root, c);
    for (auto& v : c) v /= static_cast<std::int64_t>(rec);
    for (std::size_t k = 0; k < all.size() / rec; ++k) out.append_packed(&all[k * rec], false);
  }
  if (counts) *counts = c;
  if (by_id && out.n_owned() > 1) {
    std::vector<std::uint32_t> order(out.n_owned());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return out.id[a] < out.id[b]; });
    out.permute(order);
  }
  return out;
}

}  // namespace fracsph
