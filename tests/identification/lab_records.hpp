#pragma once
// Lab records for the identification tests, made without the library's virtual lab or actuator
// simulator: linear actuators exactly in the frequency domain (a periodic record is the steady
// state of the repeated excitation, so the measurement at each sample is the sum over the command's
// DFT bins of G(jw) E(jw) times the intersample factor, with the aliases w + k ws), nonlinear ones
// (backlash, friction) by RK4 integration of Eq. (1) at 16 substeps per sample with the command held.
#include <cmath>
#include <complex>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <unsupported/Eigen/FFT>

#include "identification/measured_data.hpp"

namespace rths::test {

constexpr double kPi = 3.14159265358979323846;

enum class Hold { kZoh, kFoh, kBl };
enum class Excitation { kNoise, kMultisine, kChirp };
enum class SensorNoise { kWhite, kPink, kLowPass };

struct RecordSpec {
  std::array<double, 4> servo{};  // a3, a2, a1, a0
  // Linear effects as a factor of s (identity by default).
  std::function<std::complex<double>(std::complex<double>)> factor = [](std::complex<double>) { return 1.0; };
  Hold hold = Hold::kZoh;
  Excitation excitation = Excitation::kNoise;
  SensorNoise sensor = SensorNoise::kWhite;
  double seconds = 60.0, fs = 1024.0, band_hz = 30.0, rms = 0.15, noise_rms = 0.002;
  double backlash_width = 0.0;              // nonlinear: play operator on the output
  double coulomb = 0.0, viscous_s = 0.0;    // nonlinear: y = x - c sign(x') - d x'
  double offset = 0.0, drift_per_s = 0.0;   // added to the measurement
  int quantisation_bits = 0;                // 0: none; else the measurement rounded to 2 * range / 2^bits
  std::uint64_t seed = 1;
};

inline std::complex<double> Servo(const std::array<double, 4>& a, std::complex<double> s) {
  return a[3] / ((((s + a[0]) * s + a[1]) * s + a[2]) * s + a[3]);
}

inline std::vector<double> Command(const RecordSpec& r, std::mt19937_64& gen) {
  const int n = static_cast<int>(std::lround(r.seconds * r.fs));
  std::vector<double> u(n);
  if (r.excitation == Excitation::kChirp) {
    // Linear chirp from 0.1 Hz to the band edge over the record, amplitude-tapered over 1 s.
    const double f0 = 0.1, f1 = r.band_hz;
    for (int k = 0; k < n; ++k) {
      const double t = k / r.fs;
      const double taper = std::min(1.0, std::min(t, r.seconds - t));
      u[k] = taper * std::sin(2 * kPi * (f0 * t + 0.5 * (f1 - f0) / r.seconds * t * t));
    }
  } else {
    Eigen::FFT<double> fft;
    std::vector<std::complex<double>> spectrum(n / 2 + 1, 0.0);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> phase(0.0, 2 * kPi);
    for (int b = 1; b < n / 2; ++b) {
      if (b * r.fs / n > r.band_hz) break;
      spectrum[b] = r.excitation == Excitation::kNoise ? std::complex<double>(normal(gen), normal(gen))
                                                       : std::polar(1.0, phase(gen));
    }
    std::vector<std::complex<double>> full(n);
    for (int b = 0; b <= n / 2; ++b) full[b] = spectrum[b];
    for (int b = 1; b < (n + 1) / 2; ++b) full[n - b] = std::conj(spectrum[b]);
    std::vector<std::complex<double>> time;
    fft.inv(time, full);
    for (int k = 0; k < n; ++k) u[k] = time[k].real();
  }
  double p = 0.0;
  for (double v : u) p += v * v;
  const double scale = r.rms / std::sqrt(p / n);
  for (double& v : u) v *= scale;
  return u;
}

inline std::complex<double> Intersample(Hold h, double w, double t) {
  if (w == 0.0) return 1.0;
  switch (h) {
    case Hold::kZoh: return (1.0 - std::exp(std::complex<double>(0.0, -w * t))) / std::complex<double>(0.0, w * t);
    case Hold::kFoh: {
      const double s = std::sin(0.5 * w * t) / (0.5 * w * t);
      return s * s;
    }
    case Hold::kBl: return std::abs(w) < kPi / t ? 1.0 : 0.0;
  }
  return 1.0;
}

// Steady-state periodic response of the linear actuator, with the aliases |k| <= 8.
inline std::vector<double> LinearResponse(const RecordSpec& r, const std::vector<double>& u) {
  const int n = static_cast<int>(u.size());
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, u);
  const double t = 1.0 / r.fs, ws = 2 * kPi * r.fs;
  for (int b = 0; b < n; ++b) {
    const double wb = 2 * kPi * r.fs * (b <= n / 2 ? b : b - n) / n;
    std::complex<double> h = 0.0;
    for (int k = -8; k <= 8; ++k) {
      const double w = wb + k * ws;
      const std::complex<double> s(0.0, w);
      h += Servo(r.servo, s) * r.factor(s) * Intersample(r.hold, w, t);
    }
    spectrum[b] *= h;
  }
  std::vector<std::complex<double>> y;
  fft.inv(y, spectrum);
  std::vector<double> out(n);
  for (int k = 0; k < n; ++k) out[k] = y[k].real();
  return out;
}

// RK4 of Eq. (1) with the command held over each sample; x[k], v[k] at t_k before u[k] acts.
inline void NonlinearServo(const RecordSpec& r, const std::vector<double>& u, std::vector<double>& x,
                           std::vector<double>& v) {
  const int n = static_cast<int>(u.size()), sub = 16;
  const double h = 1.0 / (r.fs * sub);
  const auto& a = r.servo;
  std::array<double, 4> z{0, 0, 0, 0};  // position and its first three derivatives
  auto f = [&](const std::array<double, 4>& s, double in) {
    return std::array<double, 4>{s[1], s[2], s[3], a[3] * in - a[0] * s[3] - a[1] * s[2] - a[2] * s[1] - a[3] * s[0]};
  };
  x.resize(n);
  v.resize(n);
  for (int k = 0; k < n; ++k) {
    x[k] = z[0];
    v[k] = z[1];
    for (int i = 0; i < sub; ++i) {
      const auto k1 = f(z, u[k]);
      std::array<double, 4> m;
      for (int j = 0; j < 4; ++j) m[j] = z[j] + 0.5 * h * k1[j];
      const auto k2 = f(m, u[k]);
      for (int j = 0; j < 4; ++j) m[j] = z[j] + 0.5 * h * k2[j];
      const auto k3 = f(m, u[k]);
      for (int j = 0; j < 4; ++j) m[j] = z[j] + h * k3[j];
      const auto k4 = f(m, u[k]);
      for (int j = 0; j < 4; ++j) z[j] += h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
  }
}

inline std::vector<double> SensorNoiseSamples(const RecordSpec& r, int n, std::mt19937_64& gen) {
  std::normal_distribution<double> normal;
  std::vector<double> e(n);
  for (double& v : e) v = normal(gen);
  if (r.sensor == SensorNoise::kLowPass) {
    // First-order low-pass at 20 Hz.
    const double a = std::exp(-2 * kPi * 20.0 / r.fs);
    double s = 0.0;
    for (double& v : e) v = s = a * s + (1 - a) * v;
  } else if (r.sensor == SensorNoise::kPink) {
    Eigen::FFT<double> fft;
    std::vector<std::complex<double>> spectrum;
    fft.fwd(spectrum, e);
    for (int b = 1; b < n; ++b) spectrum[b] /= std::sqrt(static_cast<double>(std::min(b, n - b)));
    spectrum[0] = 0.0;
    std::vector<std::complex<double>> t;
    fft.inv(t, spectrum);
    for (int k = 0; k < n; ++k) e[k] = t[k].real();
  }
  double p = 0.0;
  for (double v : e) p += v * v;
  const double scale = r.noise_rms / std::sqrt(p / n + 1e-300);
  for (double& v : e) v *= scale;
  return e;
}

inline identification::MeasuredData MakeRecord(const RecordSpec& r) {
  std::mt19937_64 gen(r.seed);
  const std::vector<double> u = Command(r, gen);
  const int n = static_cast<int>(u.size());
  std::vector<double> y;
  if (r.backlash_width > 0.0 || r.coulomb > 0.0 || r.viscous_s > 0.0) {
    std::vector<double> x, v;
    NonlinearServo(r, u, x, v);
    double play = 0.0;
    y.resize(n);
    for (int k = 0; k < n; ++k) {
      double out = x[k] - r.coulomb * ((v[k] > 0) - (v[k] < 0)) - r.viscous_s * v[k];
      if (r.backlash_width > 0.0) {
        play = std::min(std::max(play, out - 0.5 * r.backlash_width), out + 0.5 * r.backlash_width);
        out = play;
      }
      y[k] = out;
    }
  } else {
    y = LinearResponse(r, u);
  }
  const auto noise = SensorNoiseSamples(r, n, gen);
  double range = 0.0;
  for (double v : y) range = std::max(range, std::abs(v));
  std::vector<double> time(n);
  for (int k = 0; k < n; ++k) {
    time[k] = k / r.fs;
    y[k] += noise[k] + r.offset + r.drift_per_s * time[k];
    if (r.quantisation_bits > 0) {
      const double lsb = 2.0 * 1.2 * range / std::pow(2.0, r.quantisation_bits);
      y[k] = lsb * std::round(y[k] / lsb);
    }
  }
  return identification::MakeMeasuredData(time, u, y, "test record seed " + std::to_string(r.seed));
}

// Eq. (22) and Eq. (12) of the paper, written out here: a3, a2, a1, a0.
constexpr std::array<double, 4> kExperimental{954.5, 5.712e5, 1.716e8, 1.942e10};
constexpr std::array<double, 4> kTang2018{714.5, 3.393e5, 6.469e7, 5.659e9};

}  // namespace rths::test
