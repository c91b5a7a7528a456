#pragma once
// Records of a rational actuator with a delay made without the library: the exact periodic steady
// state of a held (ZOH) low-passed noise command through G, aliases included, plus white sensor
// noise.
#include <cmath>
#include <complex>
#include <functional>
#include <random>
#include <vector>

#include <unsupported/Eigen/FFT>

#include "identification/measured_data.hpp"
#include "simulation/ground_motion.hpp"
#include "lab_records.hpp"

namespace rths::test {

using Tf = std::function<std::complex<double>(std::complex<double>)>;

// The periodic steady state of the actuator g(s) driven by the held (ZOH) command u, sampled at
// fs: each DFT bin times the sum over aliases of G(jw) H_zoh(jw), plus white sensor noise.
inline rths::identification::MeasuredData RecordOf(const Tf& g, const std::vector<double>& u, double fs, double noise,
                                                   std::uint64_t seed) {
  const int n = static_cast<int>(u.size());
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, u);
  const double t = 1.0 / fs, ws = 2 * kPi * fs;
  for (int b = 0; b < n; ++b) {
    const double wb = 2 * kPi * fs * (b <= n / 2 ? b : b - n) / n;
    std::complex<double> h = 0.0;
    for (int k = -8; k <= 8; ++k) {
      const double w = wb + k * ws;
      h += (w == 0.0 ? g(0.0) : g({0.0, w})) * rths::test::Intersample(rths::test::Hold::kZoh, w, t);
    }
    spectrum[b] *= h;
  }
  std::vector<std::complex<double>> y;
  fft.inv(y, spectrum);
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> normal(0.0, noise);
  std::vector<double> time(n), measured(n);
  for (int k = 0; k < n; ++k) {
    time[k] = k / fs;
    measured[k] = y[k].real() + normal(gen);
  }
  return rths::identification::MakeMeasuredData(time, u, measured, "generated");
}

// A record of g(s) under low-passed noise: white noise through a second-order low-pass at band_hz
// (a smooth roll-off, as a lab's filtered noise; a brick-wall spectrum biases the Welch estimate at
// its edge), 0.15 RMS.
inline rths::identification::MeasuredData Record(const Tf& g, std::uint64_t seed, double seconds = 40.0, double fs = 1000.0,
                                                 double band_hz = 20.0, double noise = 0.002) {
  std::mt19937_64 gen(seed);
  const int n = static_cast<int>(std::lround(seconds * fs));
  std::normal_distribution<double> white;
  std::vector<double> excitation(n);
  for (double& x : excitation) x = white(gen);
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, excitation);
  for (int b = 0; b < n; ++b) {
    const double f = fs * (b <= n / 2 ? b : b - n) / n;
    const std::complex<double> lp = 1.0 / ((1.0 + std::complex<double>(0.0, f / band_hz)) * (1.0 + std::complex<double>(0.0, f / band_hz)));
    spectrum[b] *= lp;
  }
  std::vector<std::complex<double>> filtered;
  fft.inv(filtered, spectrum);
  std::vector<double> u(n);
  double p = 0.0;
  for (int k = 0; k < n; ++k) p += filtered[k].real() * filtered[k].real();
  for (int k = 0; k < n; ++k) u[k] = 0.15 * filtered[k].real() / std::sqrt(p / n);
  return RecordOf(g, u, fs, noise, seed + 1000003);
}

// A bang-bang positioning command: +-amplitude, switching every `period_s / 2`.
inline std::vector<double> BangBang(double seconds, double fs, double period_s, double amplitude = 1.0) {
  std::vector<double> u(static_cast<std::size_t>(std::lround(seconds * fs)));
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = std::fmod(k / fs, period_s) < 0.5 * period_s ? amplitude : -amplitude;
  return u;
}

// A linear chirp from f0 to f1 over the record, tapered over 1 s at either end.
inline std::vector<double> Chirp(double seconds, double fs, double f0, double f1, double amplitude = 1.0) {
  std::vector<double> u(static_cast<std::size_t>(std::lround(seconds * fs)));
  for (std::size_t k = 0; k < u.size(); ++k) {
    const double t = k / fs;
    const double taper = std::min(1.0, std::min(t, seconds - t));
    u[k] = amplitude * taper * std::sin(2 * kPi * (f0 * t + 0.5 * (f1 - f0) / seconds * t * t));
  }
  return u;
}

// The command an RTHS test sends: the displacement [mm] of a 2 Hz, 5 % damped storey under El
// Centro 1940 NS (its first 30 s, then 30 s of free decay), computed here in the frequency domain
// and linearly resampled to fs.
inline std::vector<double> EarthquakeTrackingCommand(double fs) {
  const auto motion =
      rths::simulation::ReadAt2File(std::string(RTHS_SHARED_DIR) + "/data/ground_motions/elcentro_1940_ns_dt002.at2");
  const double dt = motion.time_step_s, wn = 2 * kPi * 2.0, zeta = 0.05;
  const std::size_t m = std::min<std::size_t>(motion.size(), static_cast<std::size_t>(30.0 / dt));
  std::vector<double> a(2 * m, 0.0);  // zero padded: the response decays after the record
  for (std::size_t k = 0; k < m; ++k) a[k] = motion.acceleration_m_s2[k];
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, a);
  for (std::size_t b = 0; b < spectrum.size(); ++b) {
    const double w = 2 * kPi * (b <= a.size() / 2 ? double(b) : double(b) - double(a.size())) / (a.size() * dt);
    spectrum[b] *= -1.0 / std::complex<double>(wn * wn - w * w, 2 * zeta * wn * w);
  }
  std::vector<std::complex<double>> x;
  fft.inv(x, spectrum);
  std::vector<double> u(static_cast<std::size_t>(2 * m * dt * fs));
  for (std::size_t k = 0; k < u.size(); ++k) {
    const double t = k / fs / dt;
    const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(t), x.size() - 2);
    u[k] = 1000.0 * (x[i].real() + (t - i) * (x[i + 1].real() - x[i].real()));
  }
  return u;
}

}  // namespace rths::test
