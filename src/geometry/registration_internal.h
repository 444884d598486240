// What registration.cc and registration_verify.cc share and the public header does not show.
#pragma once

#include <string>

#include "parvis/core/status.h"
#include "parvis/geometry/registration.h"

namespace parvis {

// alpha finite and >= 0, beta in [0, 1]; InvalidArgument prefixed with fn otherwise.
Status CheckVerificationOptions(const VerificationOptions& v, const std::string& fn);

}  // namespace parvis
