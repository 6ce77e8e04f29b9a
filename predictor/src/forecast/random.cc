// Implementation of foresight/predictor/random.h.
#include "foresight/predictor/random.h"

#include <cmath>

namespace foresight {

namespace {

constexpr int kLayers = 128;
constexpr double kR = 3.442619855899;       // start of the tail
constexpr double kV = 9.91256303526217e-3;  // area of each layer

// x[i]: right edges of the layers (x[0] the bottom layer's equivalent width V / f(R), x[128] =
// 0); ratio[i] = x[i + 1] / x[i], the part of layer i that lies under the curve for sure.
struct ZigguratTables {
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers> ratio{};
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
  }
};

const ZigguratTables& Tables() {
  static const ZigguratTables tables;
  return tables;
}

std::uint64_t SplitMix64(std::uint64_t* state) {
  std::uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

Xoshiro256::Xoshiro256(std::uint64_t seed) {
  for (auto& word : s_) word = SplitMix64(&seed);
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

double NormalRng::Next() {
  const ZigguratTables& t = Tables();
  for (;;) {
    const std::uint64_t bits = bits_.Next();
    // The top 53 bits give u in (-1, 1); the low 7 bits the layer (independent bits).
    const double u = 2.0 * ((static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53) - 1.0;
    const int i = static_cast<int>(bits & (kLayers - 1));
    if (std::abs(u) < t.ratio[i]) return u * t.x[i];  // inside the layer's rectangle: ~99 %
    if (i == 0) return Tail(u < 0.0);
    const double x = u * t.x[i];
    const double f0 = std::exp(-0.5 * (t.x[i] * t.x[i] - x * x));
    const double f1 = std::exp(-0.5 * (t.x[i + 1] * t.x[i + 1] - x * x));
    if (f1 + bits_.NextOpenUnit() * (f0 - f1) < 1.0) return x;
  }
}

}  // namespace foresight
