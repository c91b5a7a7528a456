#include "stability/batch_stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "lti/check.hpp"

namespace rths::stability {

namespace {

// Routh's array for a polynomial of exact degree N, in descending powers, two rows at a time.
// The rows are padded with zeros to a fixed length so that the compiler can unroll everything.
// Routh's criterion is exact: all roots in the open left half-plane iff every first-column
// entry is positive (with a positive leading coefficient). A pivot that is not clearly positive
// relative to its row answers "not stable".
template <int N>
bool RouthFixed(const double* c, double relative_zero) {
  constexpr int kLength = N / 2 + 1;
  const double sign = c[N] > 0.0 ? 1.0 : -1.0;
  // The necessary condition (all coefficients of one sign) rejects most unstable samples early.
  for (int i = 0; i <= N; ++i)
    if (!(sign * c[i] > 0.0)) return false;
  double r0[kLength + 1], r1[kLength + 1];
  for (int i = 0; i <= kLength; ++i) {
    r0[i] = (N - 2 * i >= 0) ? sign * c[N - 2 * i] : 0.0;
    r1[i] = (N - 1 - 2 * i >= 0) ? sign * c[N - 1 - 2 * i] : 0.0;
  }
  for (int row = 0; row < N; ++row) {
    double magnitude = 0.0;
    for (int i = 0; i < kLength; ++i) magnitude = std::max(magnitude, std::abs(r0[i]));
    if (!(r1[0] > relative_zero * magnitude)) return false;
    const double factor = r0[0] / r1[0];
    double r2[kLength + 1];
    for (int i = 0; i < kLength; ++i) r2[i] = r0[i + 1] - factor * r1[i + 1];
    r2[kLength] = 0.0;
    for (int i = 0; i <= kLength; ++i) {
      r0[i] = r1[i];
      r1[i] = r2[i];
    }
  }
  return true;
}

using RouthFunction = bool (*)(const double*, double);

template <std::size_t... I>
constexpr std::array<RouthFunction, sizeof...(I)> MakeRouthTable(std::index_sequence<I...>) {
  return {{&RouthFixed<static_cast<int>(I) + 1>...}};
}

constexpr auto kRouthTable = MakeRouthTable(std::make_index_sequence<kMaxBatchDegree>{});

template <int N>
std::size_t CountUnstableFixed(const std::array<double, kMaxBatchDegree + 1>& base,
                               const std::array<std::array<double, kMaxBatchDegree + 1>, 4>& basis,
                               const double* m3, const double* m2, const double* m1, const double* m0, std::size_t count,
                               std::uint8_t* stable, double relative_zero) {
  std::size_t unstable = 0;
  double c[N + 1];
  for (std::size_t s = 0; s < count; ++s) {
    for (int j = 0; j <= N; ++j)
      c[j] = base[j] + m3[s] * basis[0][j] + m2[s] * basis[1][j] + m1[s] * basis[2][j] + m0[s] * basis[3][j];
    const bool ok = RouthFixed<N>(c, relative_zero);
    unstable += ok ? 0 : 1;
    if (stable) stable[s] = ok ? 1 : 0;
  }
  return unstable;
}

using CountFunction = std::size_t (*)(const std::array<double, kMaxBatchDegree + 1>&,
                                      const std::array<std::array<double, kMaxBatchDegree + 1>, 4>&, const double*,
                                      const double*, const double*, const double*, std::size_t, std::uint8_t*, double);

template <std::size_t... I>
constexpr std::array<CountFunction, sizeof...(I)> MakeCountTable(std::index_sequence<I...>) {
  return {{&CountUnstableFixed<static_cast<int>(I) + 1>...}};
}

constexpr auto kCountTable = MakeCountTable(std::make_index_sequence<kMaxBatchDegree>{});

}  // namespace

bool RouthHurwitzStable(const double* ascending, int degree, double relative_zero) {
  if (degree < 1 || degree > kMaxBatchDegree)
    throw std::invalid_argument(fmt::format("RouthHurwitzStable: degree = {} must be in [1, {}]", degree, kMaxBatchDegree));
  if (ascending[degree] == 0.0) return false;  // not of the stated degree: a root at infinity
  for (int i = 0; i <= degree; ++i)
    if (!std::isfinite(ascending[i])) return false;
  return kRouthTable[degree - 1](ascending, relative_zero);
}

void BatchStabilityOptions::Validate() const {
  if (!(relative_zero > 0.0 && relative_zero <= 1e-3))
    throw std::invalid_argument(fmt::format("BatchStabilityOptions::relative_zero = {:g} must be in (0, 1e-3]", relative_zero));
}

BatchCharacteristic::BatchCharacteristic(const model::RthsLoop& loop, double ratio, const BatchStabilityOptions& options)
    : ratio_(ratio), relative_zero_(options.relative_zero), nominal_(loop.servo().coefficients()) {
  options.Validate();
  if (!std::isfinite(ratio))
    throw std::invalid_argument(fmt::format("BatchCharacteristic: ratio = {:g} must be finite", ratio));
  const lti::Polynomial d0 = model::StructureDenominator(loop.structure());
  const lti::Polynomial n = model::SpecimenPolynomial(loop.structure(), loop.term());
  const auto& c = loop.compensator();
  const lti::Polynomial cn = c ? c->num() : lti::Polynomial{1.0};
  const lti::Polynomial cd = c ? c->den() : lti::Polynomial{1.0};
  const lti::Polynomial q = (d0 - n * ratio) * cd;
  auto shift = [](const lti::Polynomial& p, int k) {  // p * s^k
    std::vector<double> a(static_cast<std::size_t>(k), 0.0);
    for (int i = 0; i <= p.degree(); ++i) a.push_back(p[i]);
    return lti::Polynomial::FromAscending(a);
  };
  frequency_scale_ = loop.Affine().frequency_scale;
  const double k = frequency_scale_;
  const lti::Polynomial e_base = shift(q, 4).ScaledVariable(k);
  const std::array<lti::Polynomial, 4> e{
      (shift(q, 3) * nominal_[0]).ScaledVariable(k), (shift(q, 2) * nominal_[1]).ScaledVariable(k),
      (shift(q, 1) * nominal_[2]).ScaledVariable(k), ((q + n * cn * ratio) * nominal_[3]).ScaledVariable(k)};
  const lti::Polynomial nominal = e_base + e[0] + e[1] + e[2] + e[3];
  degree_ = nominal.degree();
  if (degree_ > kMaxBatchDegree)
    throw std::invalid_argument(fmt::format("BatchCharacteristic: characteristic degree {} exceeds the kernel's maximum {}",
                                            degree_, kMaxBatchDegree));
  // The leading coefficient comes from Q s^4 alone, so every sample has the nominal degree.
  RTHS_CHECK(degree_ >= 1 && e_base.degree() == degree_);
  const double norm = nominal.ascending().cwiseAbs().maxCoeff();
  RTHS_CHECK(norm > 0.0 && std::isfinite(norm));
  for (int j = 0; j <= degree_; ++j) {
    base_[j] = e_base[j] / norm;
    for (int i = 0; i < 4; ++i) basis_[i][j] = e[i][j] / norm;
  }
}

void BatchCharacteristic::Coefficients(const std::array<double, 4>& m, double* c) const {
  for (int j = 0; j <= degree_; ++j)
    c[j] = base_[j] + m[0] * basis_[0][j] + m[1] * basis_[1][j] + m[2] * basis_[2][j] + m[3] * basis_[3][j];
}

lti::Polynomial BatchCharacteristic::ScaledPolynomial(const std::array<double, 4>& m) const {
  std::vector<double> c(static_cast<std::size_t>(degree_) + 1);
  Coefficients(m, c.data());
  return lti::Polynomial::FromAscending(c);
}

bool BatchCharacteristic::IsStable(const std::array<double, 4>& m) const {
  double c[kMaxBatchDegree + 1];
  Coefficients(m, c);
  return kRouthTable[degree_ - 1](c, relative_zero_);
}

double BatchCharacteristic::SpectralAbscissa(const std::array<double, 4>& m) const {
  double a = -std::numeric_limits<double>::infinity();
  for (const auto& r : ScaledPolynomial(m).Roots()) a = std::max(a, r.real());
  return a * frequency_scale_;
}

std::size_t BatchCharacteristic::CountUnstable(const double* m3, const double* m2, const double* m1, const double* m0,
                                               std::size_t count, std::uint8_t* stable) const {
  return kCountTable[degree_ - 1](base_, basis_, m3, m2, m1, m0, count, stable, relative_zero_);
}

}  // namespace rths::stability
