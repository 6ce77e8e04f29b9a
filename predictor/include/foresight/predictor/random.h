// Fast, seeded standard-normal draws for sampling forecasts.
//
// std::normal_distribution costs ~30 ns a draw, and an occupancy needs about a million of them
// (200 samples x 96 groups x 53 draws). NormalRng uses xoshiro256++ (Blackman and Vigna, 2018)
// seeded through splitmix64, and Marsaglia and Tsang's ziggurat (2000) with 256 layers in
// Doornik's formulation (2005): a few ns a draw, the same stream for a seed on every machine.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace foresight {

/// SplitMix64 (Steele, Lea and Flood, 2014): the output of a splitmix64 sequence whose state
/// was x, i.e. the 64-bit mix of x + 0x9e3779b97f4a7c15. Seeds the generators below and derives
/// independent seeds from (seed, index) pairs elsewhere.
std::uint64_t SplitMix64(std::uint64_t x);

/// xoshiro256++: 64-bit outputs, period 2^256 - 1.
class Xoshiro256 {
 public:
  explicit Xoshiro256(std::uint64_t seed);
  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  /// Uniform on the open interval (0, 1), 53 random bits.
  double NextOpenUnit() { return (static_cast<double>(Next() >> 11) + 0.5) * 0x1.0p-53; }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
};

/// Standard normal draws by the ziggurat method.
class NormalRng {
 public:
  explicit NormalRng(std::uint64_t seed);
  double Next();
  /// Fills out[0..n) with draws, about 1 ns each. The first try of every draw takes its bits
  /// from kLanes interleaved xoshiro256++ streams, which the compiler vectorises; the ~1 % of
  /// draws the ziggurat rejects at first continue from the scalar stream. So the values differ
  /// from n calls of Next(), but a seed still fixes them.
  void Fill(double* out, std::ptrdiff_t n);

 private:
  static constexpr int kLanes = 4;
  double Tail(bool negative);
  double Retry(std::uint64_t first_bits);  // the rest of the ziggurat after a failed first try
  Xoshiro256 bits_;
  std::array<std::array<std::uint64_t, kLanes>, 4> lanes_{};  // lanes_[word][lane]
};

}  // namespace foresight
