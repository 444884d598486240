// The bounds of a platform file, shared by its reader (platform_file.cc) and the range
// checks of ValidatePlatformModel (simulator.cc).
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>

namespace parvis::rtm::platform_limits {

constexpr int kMaxCores = 4096;
constexpr int kMaxLevels = 64;
constexpr int kMaxVoltCoefficients = 4;
constexpr int kMaxCoreTypes = 16;
constexpr double kMaxFreqMhz = 100000.0;
constexpr double kMaxVolt = 3.0;
constexpr double kMaxSigma = 0.2;
constexpr double kNoiseClamp = 4.0;  // |z| <= 4: 1 - 4 * 0.2 > 0, so noisy values stay > 0
constexpr double kMaxSettleMs = 10000.0;
// Generous upper bounds for the "finite and sane" rule of the plain magnitudes.
constexpr double kMaxSeconds = 3600.0;
constexpr double kMaxGcycles = 1e6;
constexpr double kMaxWatts = 1e6;
constexpr size_t kMaxNameBytes = 64;
constexpr size_t kMaxDescriptionBytes = 1024;
constexpr int kMaxEvents = 64;
constexpr double kMaxEventTimeS = 1e6;
constexpr double kMinGcyclesScale = 0.01;
constexpr double kMaxGcyclesScale = 100;

inline bool HasControlByte(const std::string& s) {
  return std::any_of(s.begin(), s.end(),
                     [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
}

}  // namespace parvis::rtm::platform_limits
