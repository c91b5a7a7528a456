#include "model/substructure_integrator.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rths::model {

namespace {

void ValidateCommon(const Structure& structure, double ratio, double sample_time_s, const char* who) {
  structure.Validate();
  if (!std::isfinite(sample_time_s) || !(sample_time_s > 0.0))
    throw std::invalid_argument(fmt::format("{}: sample time = {:g} s must be finite and > 0", who, sample_time_s));
  if (!std::isfinite(ratio) || ratio < 0.0)
    throw std::invalid_argument(fmt::format("{}: specimen ratio p = {:g} must be finite and >= 0", who, ratio));
}

// The scheme's transfer function from u_k to x_k as numerator Z and denominator Q for given
// numerical mass, damping and stiffness (see SubstructureIntegrator::TransferFunction).
void SchemePolynomials(const SubstructureCoefficients& c, IntegrationScheme scheme, double dt, lti::Polynomial* z_num,
                       lti::Polynomial* q) {
  const lti::Polynomial zm1{-1.0, 1.0}, zp1{1.0, 1.0}, z{0.0, 1.0};
  switch (scheme) {
    case IntegrationScheme::kCentralDifference:
      *z_num = z;
      *q = zm1 * zm1 * (c.mass / (dt * dt)) + zm1 * zp1 * (c.damping / (2.0 * dt)) + z * c.stiffness;
      return;
    case IntegrationScheme::kNewmarkAverageAcceleration:
      *z_num = zp1 * zp1;
      *q = z * (zm1 * zm1 * (4.0 * c.mass / (dt * dt)) + zm1 * zp1 * (2.0 * c.damping / dt) + zp1 * zp1 * c.stiffness);
      return;
  }
}

}  // namespace

std::string to_string(IntegrationScheme scheme) {
  switch (scheme) {
    case IntegrationScheme::kCentralDifference: return "central_difference";
    case IntegrationScheme::kNewmarkAverageAcceleration: return "newmark_average";
  }
  return "?";
}

IntegrationScheme ParseIntegrationScheme(const std::string& text) {
  if (text == "central_difference") return IntegrationScheme::kCentralDifference;
  if (text == "newmark_average") return IntegrationScheme::kNewmarkAverageAcceleration;
  throw std::invalid_argument("integration scheme '" + text + "': must be central_difference or newmark_average");
}

SubstructureCoefficients NumericalSubstructureCoefficients(const Structure& structure, SpecimenTerm term, double ratio) {
  const double w = structure.omega_n();
  SubstructureCoefficients c{1.0, 2.0 * structure.damping_ratio * w, w * w};
  switch (term) {
    case SpecimenTerm::kStiffness: c.stiffness *= 1.0 - ratio; break;
    case SpecimenTerm::kMass: c.mass *= 1.0 - ratio; break;
    case SpecimenTerm::kDamping: c.damping *= 1.0 - ratio; break;
  }
  return c;
}

SubstructureIntegrator::SubstructureIntegrator(const Structure& structure, SpecimenTerm term, double ratio,
                                               IntegrationScheme scheme, double sample_time_s)
    : scheme_(scheme), dt_(sample_time_s) {
  ValidateCommon(structure, ratio, sample_time_s, "SubstructureIntegrator");
  if (!(ratio < 1.0))
    throw std::invalid_argument(fmt::format("SubstructureIntegrator: specimen ratio p = {:g} must be < 1", ratio));
  coefficients_ = NumericalSubstructureCoefficients(structure, term, ratio);
}

double SubstructureIntegrator::Step(double ground_acceleration, double specimen_force_per_mass) {
  const double u = -(ground_acceleration + specimen_force_per_mass);
  const double m = coefficients_.mass, c = coefficients_.damping, k = coefficients_.stiffness;
  switch (scheme_) {
    case IntegrationScheme::kCentralDifference: {
      // Equilibrium at sample k with central differences for x'' and x'.
      const double lead = m / (dt_ * dt_) + c / (2.0 * dt_);
      const double next = (u - k * x_ + m * (2.0 * x_ - x_previous_) / (dt_ * dt_) + c * x_previous_ / (2.0 * dt_)) / lead;
      x_previous_ = x_;
      x_ = next;
      return x_;
    }
    case IntegrationScheme::kNewmarkAverageAcceleration: {
      // Equilibrium at sample k+1, trapezoidal rule for x and x'.
      const double x_pred = x_ + dt_ * v_ + 0.25 * dt_ * dt_ * a_;
      const double v_pred = v_ + 0.5 * dt_ * a_;
      const double a_next = (u - c * v_pred - k * x_pred) / (m + 0.5 * dt_ * c + 0.25 * dt_ * dt_ * k);
      x_ = x_pred + 0.25 * dt_ * dt_ * a_next;
      v_ = v_pred + 0.5 * dt_ * a_next;
      a_ = a_next;
      return x_;
    }
  }
  return x_;
}

void SubstructureIntegrator::Reset() { x_ = x_previous_ = v_ = a_ = 0.0; }

lti::TransferFunction SubstructureIntegrator::TransferFunction() const {
  lti::Polynomial num, q;
  SchemePolynomials(coefficients_, scheme_, dt_, &num, &q);
  return lti::TransferFunction(num, q, dt_);
}

void SubstructureIntegrator::AffineParts(const Structure& structure, SpecimenTerm term, IntegrationScheme scheme,
                                         double sample_time_s, lti::Polynomial* numerator, lti::Polynomial* q0,
                                         lti::Polynomial* qp) {
  ValidateCommon(structure, 0.0, sample_time_s, "SubstructureIntegrator::AffineParts");
  lti::Polynomial q1;
  SchemePolynomials(NumericalSubstructureCoefficients(structure, term, 0.0), scheme, sample_time_s, numerator, q0);
  // Q is affine in p, so Q(p) = Q0 - p (Q0 - Q(1)).
  SchemePolynomials(NumericalSubstructureCoefficients(structure, term, 1.0), scheme, sample_time_s, numerator, &q1);
  *qp = *q0 - q1;
}

SpecimenForceFilter::SpecimenForceFilter(const Structure& structure, SpecimenTerm term, double ratio, double sample_time_s)
    : structure_(structure), term_(term), ratio_(ratio), dt_(sample_time_s) {
  ValidateCommon(structure, ratio, sample_time_s, "SpecimenForceFilter");
}

double SpecimenForceFilter::Step(double x) {
  const double w = structure_.omega_n();
  double f = 0.0;
  switch (term_) {
    case SpecimenTerm::kStiffness: f = w * w * x; break;
    case SpecimenTerm::kDamping: f = 2.0 * structure_.damping_ratio * w * (x - previous_) / dt_; break;
    case SpecimenTerm::kMass: f = (x - 2.0 * previous_ + previous2_) / (dt_ * dt_); break;
  }
  previous2_ = previous_;
  previous_ = x;
  return ratio_ * f;
}

void SpecimenForceFilter::Reset() { previous_ = previous2_ = 0.0; }

lti::TransferFunction SpecimenForceFilter::UnitRatioTransferFunction(const Structure& structure, SpecimenTerm term,
                                                                      double dt) {
  ValidateCommon(structure, 0.0, dt, "SpecimenForceFilter");
  const double w = structure.omega_n();
  switch (term) {
    case SpecimenTerm::kStiffness: return lti::TransferFunction(lti::Polynomial{w * w}, lti::Polynomial{1.0}, dt);
    case SpecimenTerm::kDamping: {
      const double c = 2.0 * structure.damping_ratio * w / dt;
      return lti::TransferFunction(lti::Polynomial{-c, c}, lti::Polynomial{0.0, 1.0}, dt);
    }
    case SpecimenTerm::kMass: {
      const double c = 1.0 / (dt * dt);
      return lti::TransferFunction(lti::Polynomial{c, -2.0 * c, c}, lti::Polynomial{0.0, 0.0, 1.0}, dt);
    }
  }
  return {};
}

lti::TransferFunction SpecimenForceFilter::TransferFunction() const {
  return UnitRatioTransferFunction(structure_, term_, dt_) * ratio_;
}

}  // namespace rths::model
