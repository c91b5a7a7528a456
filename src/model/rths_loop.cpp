#include "model/rths_loop.hpp"

#include <algorithm>

#include "lti/check.hpp"
#include "lti/stability_tests.hpp"

namespace rths::model {

RthsLoop::RthsLoop(Structure structure, SpecimenTerm term, ServoModel servo, std::optional<lti::TransferFunction> compensator)
    : structure_(structure), term_(term), servo_(std::move(servo)), compensator_(std::move(compensator)) {
  structure_.Validate();
  RTHS_CHECK(!compensator_ || !compensator_->is_discrete());
  const lti::Polynomial d0 = StructureDenominator(structure_);
  const lti::Polynomial n = SpecimenPolynomial(structure_, term_);
  const lti::Polynomial ds = servo_.Denominator();
  const lti::Polynomial cn = compensator_ ? compensator_->num() : lti::Polynomial{1.0};
  const lti::Polynomial cd = compensator_ ? compensator_->den() : lti::Polynomial{1.0};
  const lti::Polynomial ds_cd = ds * cd;
  affine_.a = d0 * ds_cd;
  affine_.loop_num = n * cn * servo_.a0();
  affine_.b = affine_.loop_num - n * ds_cd;
  affine_.frequency_scale = std::max(servo_.FrequencyScale(), structure_.omega_n());
}

RthsLoop RthsLoop::WithServo(const ServoModel& servo) const { return RthsLoop(structure_, term_, servo, compensator_); }

lti::TransferFunction RthsLoop::LoopTransferFunction(double ratio) const {
  return lti::TransferFunction(affine_.loop_num * ratio, affine_.a - (affine_.loop_num - affine_.b) * ratio);
}

std::complex<double> RthsLoop::LoopFrequencyResponse(double ratio, double omega) const {
  const std::complex<double> s(0.0, omega);
  const auto nl = affine_.loop_num(s);
  return ratio * nl / (affine_.a(s) - ratio * (nl - affine_.b(s)));
}

bool RthsLoop::IsClosedLoopStable(double ratio) const { return lti::IsHurwitz(affine_.Characteristic(ratio)); }

}  // namespace rths::model
