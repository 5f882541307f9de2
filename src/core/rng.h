// Deterministic random numbers. Every random choice in muvla draws from an Rng seeded
// explicitly; sub-streams are derived with DeriveSeed so that adding a consumer never shifts
// another consumer's stream.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>

namespace muvla::core {

// SplitMix64 finaliser: a well-mixed 64-bit hash of (seed, stream).
inline uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// A small wrapper over mt19937_64 whose distributions are implemented here (not by the
// standard library) so results are identical across compilers and library versions.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0) : engine_(seed) {}
  uint64_t NextU64() { return engine_(); }
  // Uniform double in [0, 1).
  double Uniform() { return double(engine_() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi], inclusive.
  int64_t UniformInt(int64_t lo, int64_t hi) {
    uint64_t span = uint64_t(hi - lo) + 1;
    return lo + int64_t(engine_() % span);
  }
  // Standard normal (Box-Muller, no cached second value: simpler to reason about).
  double Normal(double mean = 0.0, double std = 1.0) {
    double u1 = Uniform();
    double u2 = Uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    return mean + std * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  bool Bernoulli(double p) { return Uniform() < p; }

  // Exact engine state as text (mt19937_64's operator<<), for bit-exact resume.
  std::string SaveState() const {
    std::ostringstream out;
    out << engine_;
    return out.str();
  }
  // Restores a SaveState() string; returns false (state unchanged) when it does not parse.
  bool LoadState(const std::string& state) {
    std::istringstream in(state);
    std::mt19937_64 engine;
    in >> engine;
    if (in.fail()) return false;
    engine_ = engine;
    return true;
  }
  bool operator==(const Rng& other) const { return engine_ == other.engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace muvla::core
