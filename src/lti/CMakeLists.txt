rths_module(lti DEPS Eigen3::Eigen fmt::fmt)
