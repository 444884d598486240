// Matching of binary descriptors (parvis/geometry/registration.h): brute-force Hamming
// nearest and second nearest, the ratio test and the mutual check.
#include <algorithm>
#include <bit>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "parvis/core/message_text.h"
#include "parvis/geometry/registration.h"

namespace parvis {
namespace {

#if defined(__x86_64__) || defined(__i386__)
__attribute__((target("popcnt"))) int HammingPopcnt(const BinaryDescriptor& a,
                                                    const BinaryDescriptor& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}
#endif
int HammingPortable(const BinaryDescriptor& a, const BinaryDescriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

// Nearest and second-nearest of each query among `train`, queries in parallel chunks.
struct Nearest {
  int index = -1, d1 = std::numeric_limits<int>::max(), d2 = std::numeric_limits<int>::max();
};

template <typename Dist>
void NearestAll(const std::vector<BinaryDescriptor>& query,
                const std::vector<BinaryDescriptor>& train, Executor& ex, std::vector<Nearest>& out,
                Dist dist) {
  out.assign(query.size(), Nearest{});
  constexpr int kChunk = 32;
  const int64_t n = static_cast<int64_t>(query.size());
  ex.ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t t, int) {
    const int64_t end = std::min(n, (t + 1) * kChunk);
    for (int64_t i = t * kChunk; i < end; ++i) {
      Nearest b;
      for (size_t j = 0; j < train.size(); ++j) {
        const int d = dist(query[i], train[j]);
        if (d < b.d1) {
          b.d2 = b.d1, b.d1 = d, b.index = static_cast<int>(j);
        } else if (d < b.d2) {
          b.d2 = d;
        }
      }
      out[i] = b;
    }
  });
}

void NearestAll(const std::vector<BinaryDescriptor>& query,
                const std::vector<BinaryDescriptor>& train, Executor& ex,
                std::vector<Nearest>& out) {
#if defined(__x86_64__) || defined(__i386__)
  if (__builtin_cpu_supports("popcnt")) return NearestAll(query, train, ex, out, HammingPopcnt);
#endif
  NearestAll(query, train, ex, out, HammingPortable);
}

}  // namespace

struct MatchWorkspace::Impl {
  std::vector<Nearest> fwd, bwd;
};

MatchWorkspace::MatchWorkspace() : impl_(std::make_unique<Impl>()) {}
MatchWorkspace::~MatchWorkspace() = default;
MatchWorkspace::MatchWorkspace(MatchWorkspace&&) noexcept = default;
MatchWorkspace& MatchWorkspace::operator=(MatchWorkspace&&) noexcept = default;
MatchWorkspace::Impl& WorkspaceImpl(MatchWorkspace& w) {
  if (!w.impl_) w.impl_ = std::make_unique<MatchWorkspace::Impl>();
  return *w.impl_;
}

Status CheckMatchOptions(const MatchOptions& o) {
  if (!(o.ratio > 0 && o.ratio <= 1)) {
    return InvalidArgumentError("MatchFeatures: ratio must be in (0, 1], got " + NumText(o.ratio));
  }
  return Status::Ok();
}

Status MatchFeatures(const Features& f1, const Features& f2, const MatchOptions& o, Executor& ex,
                     std::vector<FeatureMatch>& matches, MatchWorkspace& workspace,
                     MatchStats* stats) {
  PARVIS_RETURN_IF_ERROR(CheckMatchOptions(o));
  for (const Features* f : {&f1, &f2}) {
    if (f->keypoints.size() != f->descriptors.size()) {
      return InvalidArgumentError("MatchFeatures: features" + std::string(f == &f1 ? "1" : "2") +
                                  " has " + std::to_string(f->keypoints.size()) +
                                  " keypoints but " + std::to_string(f->descriptors.size()) +
                                  " descriptors");
    }
  }
  matches.clear();
  MatchStats st;
  st.queries = static_cast<int>(f1.descriptors.size());
  if (f1.descriptors.empty() || f2.descriptors.empty()) {
    if (stats) *stats = st;
    return Status::Ok();
  }
  MatchWorkspace::Impl& W = WorkspaceImpl(workspace);
  std::vector<Nearest>&fwd = W.fwd, &bwd = W.bwd;
  NearestAll(f1.descriptors, f2.descriptors, ex, fwd);
  if (o.mutual) NearestAll(f2.descriptors, f1.descriptors, ex, bwd);
  for (size_t i = 0; i < fwd.size(); ++i) {
    const Nearest& b = fwd[i];
    if (b.index < 0) continue;
    // Ratio test; with one train feature there is no second nearest and it passes.
    if (o.ratio < 1 && b.d2 != std::numeric_limits<int>::max() && !(b.d1 < o.ratio * b.d2)) {
      ++st.ratio_rejected;
      continue;
    }
    if (o.mutual && bwd[b.index].index != static_cast<int>(i)) {
      ++st.mutual_rejected;
      continue;
    }
    matches.push_back({static_cast<int>(i), b.index, b.d1});
  }
  if (stats) *stats = st;
  return Status::Ok();
}

}  // namespace parvis
