#include "neighbor/neighbor_list.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>

namespace grains {

namespace {
inline int wrap_index(int k, int n) {
  if (k >= 0 && k < n) return k;  // the common cases without an integer division
  if (k < 0 && k >= -n) return k + n;
  if (k >= n && k < 2 * n) return k - n;
  k %= n;
  return k < 0 ? k + n : k;
}

// LeesEdwardsBox::minimum_image with the rounding inlined (nearest integer, ties to even; the
// x86-64 baseline would call libm) and the quotient taken as d * (1/L): the two roundings can
// differ only near half a box length, and a pair within the cutoff is far from it (the box is
// at least two cutoffs wide), so the listed pairs are the same.
struct Image {
  double lx, ly, lz, half_ly, offset, inv_lx, inv_lz;
  explicit Image(const LeesEdwardsBox& b)
      : lx(b.lx), ly(b.ly), lz(b.lz), half_ly(0.5 * b.ly), offset(b.offset), inv_lx(1.0 / b.lx), inv_lz(1.0 / b.lz) {}
  Vec3 operator()(Vec3 d) const {
    constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52
    if (d.y > half_ly) {
      d.y -= ly;
      d.x -= offset;
    } else if (d.y < -half_ly) {
      d.y += ly;
      d.x += offset;
    }
    d.x -= lx * ((d.x * inv_lx + kMagic) - kMagic);
    d.z -= lz * ((d.z * inv_lz + kMagic) - kMagic);
    return d;
  }
};
}  // namespace

std::uint64_t NeighborList::next_generation() {
  static std::atomic<std::uint64_t> counter{0};
  return ++counter;
}

double NeighborList::skin_used(double max_displacement, const LeesEdwardsBox& box) const {
  const double remap = ly_at_build_ > 0 ? std::fabs(box.ly / ly_at_build_ - 1.0) : 0.0;
  const double strain = strain_since_build_ + remap;
  // A pair first listed apart by r_i + r_j + skin can close the skin only if
  // 2 d_max + strain (r_i + r_j + 2 skin) >= skin (see the header).
  return 2.0 * max_displacement + strain * (2.0 * max_radius_ + 2.0 * skin);
}

bool NeighborList::needs_rebuild(double max_displacement, const LeesEdwardsBox& box) const {
  return builds_ == 0 || skin_used(max_displacement, box) >= skin - reach;
}

void NeighborList::collect_history(const ParticleState& p) {
  const std::size_t n = p.size();
  hist_start_.assign(n + 1, 0);
  for (std::size_t k = 0; k < pair_i.size(); ++k) {
    const Vec3& h = history[k];
    if (h.x == 0 && h.y == 0 && h.z == 0) continue;
    ++hist_start_[p.id[pair_i[k]] + 1];
    ++hist_start_[p.id[pair_j[k]] + 1];
  }
  for (std::size_t k = 0; k < n; ++k) hist_start_[k + 1] += hist_start_[k];
  hist_partner_.resize(hist_start_[n]);
  hist_value_.resize(hist_start_[n]);
  hist_fill_.assign(hist_start_.begin(), hist_start_.end() - 1);
  for (std::size_t k = 0; k < pair_i.size(); ++k) {
    const Vec3& h = history[k];
    if (h.x == 0 && h.y == 0 && h.z == 0) continue;
    const std::int32_t a = p.id[pair_i[k]], b = p.id[pair_j[k]];
    const std::int32_t sa = hist_fill_[a]++, sb = hist_fill_[b]++;
    hist_partner_[sa] = b;
    hist_value_[sa] = h;
    hist_partner_[sb] = a;
    hist_value_[sb] = -h;
  }
}

void NeighborList::bin(const ParticleState& p, const LeesEdwardsBox& box) {
  const double rc = 2.0 * max_radius_ + skin;
  ncx_ = std::max(1, static_cast<int>(box.lx / rc));
  ncy_ = std::max(1, static_cast<int>(box.ly / rc));
  ncz_ = std::max(1, static_cast<int>(box.lz / rc));
  cx_ = box.lx / ncx_;
  cy_ = box.ly / ncy_;
  cz_ = box.lz / ncz_;
  // z slowest, then y, then x; but an axis with more than twice the cells of each other one
  // (an elongated box) goes slowest, the other two keeping their order.
  std::array<int, 3> axes{2, 1, 0};
  const int count[3] = {ncx_, ncy_, ncz_};
  for (int a = 0; a < 3; ++a)
    if (count[a] > 2 * count[(a + 1) % 3] && count[a] > 2 * count[(a + 2) % 3]) {
      std::stable_partition(axes.begin(), axes.end(), [a](int b) { return b == a; });
      break;
    }
  int stride[3];
  stride[axes[2]] = 1;
  stride[axes[1]] = count[axes[2]];
  stride[axes[0]] = count[axes[2]] * count[axes[1]];
  stride_x_ = stride[0];
  stride_y_ = stride[1];
  stride_z_ = stride[2];
  const std::size_t n = p.size();
  const int ncell = ncx_ * ncy_ * ncz_;
  cell_of_.resize(n);
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Body& b = p.body[i];
    const int ix = std::min(ncx_ - 1, static_cast<int>(b.x / cx_));
    const int iy = std::min(ncy_ - 1, static_cast<int>(b.y / cy_));
    const int iz = std::min(ncz_ - 1, static_cast<int>(b.z / cz_));
    const int c = cell_index(ix, iy, iz);
    cell_of_[i] = c;
    ++cell_start_[c + 1];
  }
  for (int c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_members_.resize(n);
  std::vector<std::int32_t>& fill = hist_fill_;  // reuse as scratch
  fill.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) cell_members_[fill[cell_of_[i]]++] = static_cast<std::int32_t>(i);
}

int NeighborList::make_stencil(int c, const LeesEdwardsBox& box, int* stencil) const {
  const int ix = (c / stride_x_) % ncx_, iy = (c / stride_y_) % ncy_, iz = (c / stride_z_) % ncz_;
  int ns = 0;
  for (int dz = -1; dz <= 1; ++dz) {
    const int kz = wrap_index(iz + dz, ncz_);
    for (int dy = -1; dy <= 1; ++dy) {
      const int ky_raw = iy + dy;
      int x0 = ix - 1, nxc = 3;
      if (ky_raw < 0) {  // image below: cells whose content, shifted by -offset, is near
        x0 = static_cast<int>(std::floor(ix - 1 + box.offset / cx_));
        nxc = 4;
      } else if (ky_raw >= ncy_) {  // image above: shifted by +offset
        x0 = static_cast<int>(std::floor(ix - 1 - box.offset / cx_));
        nxc = 4;
      }
      const int ky = wrap_index(ky_raw, ncy_);
      for (int k = 0; k < nxc; ++k) stencil[ns++] = cell_index(wrap_index(x0 + k, ncx_), ky, kz);
    }
  }
  // Few cells along an axis make the wrapped stencil visit a cell twice: then sort and drop the
  // repeats. Otherwise its cells are distinct and their order does not matter (the partners of
  // each particle are sorted after the search).
  if (ncx_ < 4 || ncy_ < 3 || ncz_ < 3) {
    std::sort(stencil, stencil + ns);
    return static_cast<int>(std::unique(stencil, stencil + ns) - stencil);
  }
  return ns;
}

void NeighborList::build(ParticleState& p, const LeesEdwardsBox& box, int threads) {
  const std::size_t n = p.size();
  max_radius_ = 0;
  for (const Body& b : p.body) max_radius_ = std::max(max_radius_, b.radius);

  collect_history(p);
  // hist_fill_ is reused by bin(); the CSR itself (start/partner/value) stays intact.
  bin(p, box);
  if (sort_particles) {
    order_ = cell_members_;
    p.permute(order_);
    for (int c = 0; c < ncx_ * ncy_ * ncz_; ++c)
      for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        cell_members_[k] = k;
        cell_of_[k] = c;
      }
  }

  const bool sorted = sort_particles;
  const Image minimum_image(box);
  threads = std::max(1, threads);
  tl_i_.resize(threads);
  tl_j_.resize(threads);
  const double skin_ = skin;

#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    std::vector<std::int32_t>& li = tl_i_[t];
    std::vector<std::int32_t>& lj = tl_j_[t];
    li.clear();
    lj.clear();
    const std::size_t lo = n * t / nt, hi = n * (t + 1) / nt;
    int stencil[64];
    int ns = 0, stencil_cell = -1;
    std::size_t used = 0;  // sorted: pairs found so far (li, lj are sized ahead of it)
    for (std::size_t i = lo; i < hi; ++i) {
      const Body& bi = p.body[i];
      const int c = cell_of_[i];
      if (c != stencil_cell) {  // sorted particles: once per cell
        ns = make_stencil(c, box, stencil);
        stencil_cell = c;
      }
      if (sorted) {
        // Sorted by cell, particle k is cell_members_[k]: the members of a cell before i's all
        // have j < i, those of a cell after it j > i, and in i's own cell j > i are those after
        // it: half the candidates, and no test per candidate. A candidate is written
        // unconditionally and kept by advancing the end (no unpredictable branch). The same
        // pairs, in the same order, as the general loop below.
        std::size_t room = 0;
        for (int s = 0; s < ns; ++s)
          if (stencil[s] >= c) room += static_cast<std::size_t>(cell_start_[stencil[s] + 1] - cell_start_[stencil[s]]);
        if (lj.size() < used + room) {
          const std::size_t size = std::max(2 * lj.size(), used + room);
          li.resize(size);
          lj.resize(size);
        }
        std::int32_t* __restrict out_i = li.data();
        std::int32_t* __restrict out_j = lj.data();
        const std::int32_t ii = static_cast<std::int32_t>(i);
        const std::size_t first_j = used;
        for (int s = 0; s < ns; ++s) {
          const int cc = stencil[s];
          if (cc < c) continue;
          const int first = cc == c ? ii + 1 : cell_start_[cc];
          for (int j = first; j < cell_start_[cc + 1]; ++j) {
            const Body& bj = p.body[j];
            const Vec3 d = minimum_image({bi.x - bj.x, bi.y - bj.y, bi.z - bj.z});
            const double rc = bi.radius + bj.radius + skin_;
            out_i[used] = ii;
            out_j[used] = j;
            used += dot(d, d) < rc * rc;
          }
        }
        // Partners in increasing order (a few: insertion sort), as below.
        for (std::size_t a = first_j + 1; a < used; ++a) {
          const std::int32_t v = out_j[a];
          std::size_t b = a;
          for (; b > first_j && out_j[b - 1] > v; --b) out_j[b] = out_j[b - 1];
          out_j[b] = v;
        }
        continue;
      }
      const std::size_t first_j = li.size();
      for (int s = 0; s < ns; ++s) {
        const int cc = stencil[s];
        for (int m = cell_start_[cc]; m < cell_start_[cc + 1]; ++m) {
          const std::int32_t j = cell_members_[m];
          if (j <= static_cast<std::int32_t>(i)) continue;
          const Body& bj = p.body[j];
          const Vec3 d = minimum_image({bi.x - bj.x, bi.y - bj.y, bi.z - bj.z});
          const double rc = bi.radius + bj.radius + skin_;
          if (dot(d, d) < rc * rc) {
            li.push_back(static_cast<std::int32_t>(i));
            lj.push_back(j);
          }
        }
      }
      // Keep each particle's partners in increasing order: the list does not depend on the
      // stencil's order, so one and several threads build identical lists.
      std::sort(lj.begin() + first_j, lj.end());
    }
    if (sorted) {
      li.resize(used);
      lj.resize(used);
    }
  }

  std::size_t total = 0;
  for (int t = 0; t < threads; ++t) total += tl_i_[t].size();
  pair_i.resize(total);
  pair_j.resize(total);
  history.resize(total);
  std::size_t pos = 0;
  for (int t = 0; t < threads; ++t) {
    std::copy(tl_i_[t].begin(), tl_i_[t].end(), pair_i.begin() + pos);
    std::copy(tl_j_[t].begin(), tl_j_[t].end(), pair_j.begin() + pos);
    pos += tl_i_[t].size();
  }

  // Re-attach the carried history to the new pairs.
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t k = 0; k < total; ++k) {
    const std::int32_t a = p.id[pair_i[k]], b = p.id[pair_j[k]];
    Vec3 h{};
    for (std::int32_t s = hist_start_[a]; s < hist_start_[a + 1]; ++s)
      if (hist_partner_[s] == b) {
        h = hist_value_[s];
        break;
      }
    history[k] = h;
  }

  for (Vec3& d : p.displacement) d = Vec3{};
  strain_since_build_ = 0;
  ly_at_build_ = box.ly;
  ++builds_;
  generation_ = next_generation();
}

std::vector<std::pair<std::int32_t, std::int32_t>> NeighborList::brute_force_pairs(
    const ParticleState& p, const LeesEdwardsBox& box, double skin) {
  std::vector<std::pair<std::int32_t, std::int32_t>> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const Body &bi = p.body[i], &bj = p.body[j];
      double dvx;
      const Vec3 d = box.minimum_image({bi.x - bj.x, bi.y - bj.y, bi.z - bj.z}, dvx);
      const double rc = bi.radius + bj.radius + skin;
      if (dot(d, d) < rc * rc) out.emplace_back(std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j]));
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::pair<std::int32_t, std::int32_t>> NeighborList::id_pairs(const ParticleState& p) const {
  std::vector<std::pair<std::int32_t, std::int32_t>> out;
  for (std::size_t k = 0; k < pair_i.size(); ++k) {
    const std::int32_t a = p.id[pair_i[k]], b = p.id[pair_j[k]];
    out.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace grains
