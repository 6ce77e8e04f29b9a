// Implementation of foresight/predictor/random.h.
#include "foresight/predictor/random.h"

#include <algorithm>
#include <bit>
#include <cmath>

namespace foresight {

namespace {

constexpr int kLayers = 256;
constexpr double kR = 3.6541528853610088;  // start of the tail
constexpr double kV = 4.92867323399e-3;    // area of each layer

// x[i]: right edges of the layers (x[0] the bottom layer's equivalent width V / f(R), x[256] =
// 0); ratio[i] = x[i + 1] / x[i], the part of layer i that lies under the curve for sure.
struct ZigguratTables {
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers> ratio{};
  std::array<double, kLayers + 1> density{};  // exp(-x[i]^2 / 2), the density at the layer edges
  ZigguratTables() {
    double f = std::exp(-0.5 * kR * kR);
    x[0] = kV / f;
    x[1] = kR;
    x[kLayers] = 0.0;
    for (int i = 2; i < kLayers; ++i) {
      x[i] = std::sqrt(-2.0 * std::log(kV / x[i - 1] + f));
      f = std::exp(-0.5 * x[i] * x[i]);
    }
    for (int i = 0; i < kLayers; ++i) ratio[i] = x[i + 1] / x[i];
    for (int i = 0; i <= kLayers; ++i) density[i] = std::exp(-0.5 * x[i] * x[i]);
  }
};

const ZigguratTables& Tables() {
  static const ZigguratTables tables;
  return tables;
}

constexpr std::uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;

// One step of a splitmix64 sequence.
std::uint64_t NextSplitMix64(std::uint64_t* state) {
  const std::uint64_t z = SplitMix64(*state);
  *state += kGoldenGamma;
  return z;
}

}  // namespace

std::uint64_t SplitMix64(std::uint64_t x) {
  std::uint64_t z = x + kGoldenGamma;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

Xoshiro256::Xoshiro256(std::uint64_t seed) {
  for (auto& word : s_) word = NextSplitMix64(&seed);
}

double NormalRng::Tail(bool negative) {
  // Marsaglia's tail method for |z| > R.
  double x, y;
  do {
    x = std::log(bits_.NextOpenUnit()) / kR;
    y = std::log(bits_.NextOpenUnit());
  } while (-2.0 * y < x * x);
  return negative ? x - kR : kR - x;
}

NormalRng::NormalRng(std::uint64_t seed) : bits_(seed) {
  // The lanes continue the seed's splitmix64 sequence past the four words of bits_.
  std::uint64_t state = seed + 4 * kGoldenGamma;
  for (auto& word : lanes_) {
    for (auto& lane : word) lane = NextSplitMix64(&state);
  }
}

namespace {

// The top 52 bits give u in [-1, 1) as the mantissa of a double in [2, 4), minus 3 (exact, and
// vectorisable without AVX-512's 64-bit integer conversions); the low 7 bits, independent of
// those, pick the layer.
double UnitFromBits(std::uint64_t bits) {
  return std::bit_cast<double>((bits >> 12) | 0x4000000000000000ULL) - 3.0;
}

}  // namespace

double NormalRng::Retry(std::uint64_t bits) {
  const ZigguratTables& t = Tables();
  for (;;) {
    const double u = UnitFromBits(bits);
    const int i = static_cast<int>(bits & (kLayers - 1));
    if (std::abs(u) < t.ratio[i]) return u * t.x[i];  // inside the layer's rectangle: ~99 %
    if (i == 0) return Tail(u < 0.0);
    // The wedge: accept if a uniform height between the layer's edges lies under the density.
    const double x = u * t.x[i];
    if (t.density[i + 1] + bits_.NextOpenUnit() * (t.density[i] - t.density[i + 1]) <
        std::exp(-0.5 * x * x)) {
      return x;
    }
    bits = bits_.Next();
  }
}

double NormalRng::Next() { return Retry(bits_.Next()); }

void NormalRng::Fill(double* out, std::ptrdiff_t n) {
  const ZigguratTables& t = Tables();
  // Whole blocks of fixed size, even for a short last block: loops of a known trip count are
  // what GCC vectorises at -O2.
  constexpr int kBlock = 256;
  alignas(64) std::uint64_t bits[kBlock];
  alignas(64) double first_try[kBlock];
  alignas(64) std::int64_t rejected[kBlock];  // as wide as the bits: no lane packing
  for (std::ptrdiff_t first = 0; first < n; first += kBlock) {
    // xoshiro256++ on kLanes independent states at once (the steps of Xoshiro256::Next).
    auto& [s0, s1, s2, s3] = lanes_;
    for (int b = 0; b < kBlock; b += kLanes) {
      for (int k = 0; k < kLanes; ++k) {
        const std::uint64_t sum = s0[k] + s3[k];
        bits[b + k] = ((sum << 23) | (sum >> 41)) + s0[k];
        const std::uint64_t shifted = s1[k] << 17;
        s2[k] ^= s0[k];
        s3[k] ^= s1[k];
        s1[k] ^= s2[k];
        s0[k] ^= s3[k];
        s2[k] ^= shifted;
        s3[k] = (s3[k] << 45) | (s3[k] >> 19);
      }
    }
    // The first try of every draw, branch-free (table gathers).
    for (int b = 0; b < kBlock; ++b) {
      const double u = UnitFromBits(bits[b]);
      const std::int64_t i = static_cast<std::int64_t>(bits[b] & (kLayers - 1));
      first_try[b] = u * t.x[i];
      rejected[b] = !(std::abs(u) < t.ratio[i]);
    }
    const int count = static_cast<int>(std::min<std::ptrdiff_t>(kBlock, n - first));
    for (int b = 0; b < count; ++b) {
      out[first + b] = rejected[b] ? Retry(bits[b]) : first_try[b];
    }
  }
}

}  // namespace foresight
