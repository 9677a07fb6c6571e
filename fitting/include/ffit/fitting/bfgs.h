/// \file
/// The BFGS minimizer lives in the kernel (`ffit/kernel/bfgs.h`), so that a template type's own
/// refinements can use it; this header is kept for code that includes it from here.
#pragma once

#include "ffit/kernel/bfgs.h"
